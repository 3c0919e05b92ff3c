"""``metadata.yaml`` of a rosbag2 bag folder (format version 9, ROS 2 Jazzy), written and read.

Every key rosbag2 writes is present: ``version, storage_identifier, duration{nanoseconds},
starting_time{nanoseconds_since_epoch}, message_count, topics_with_message_count[{topic_metadata{
name, type, serialization_format, offered_qos_profiles (list), type_description_hash},
message_count}], compression_format, compression_mode, relative_file_paths, files[{path,
starting_time, duration, message_count}], custom_data, ros_distro``. The starting time is the
earliest log time of any message, the duration the span to the latest.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"


@dataclass
class TopicRecord:
    """One recorded topic: what a channel says about it, and how many messages it holds."""
    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


@dataclass
class FileRecord:
    path: str  # relative to the bag folder
    start_ns: int = 0
    end_ns: int = 0
    message_count: int = 0


def _span(start_ns: int, end_ns: int, count: int) -> tuple[int, int]:
    return (start_ns, end_ns - start_ns) if count else (0, 0)


def build_metadata(topics: list[TopicRecord], files: list[FileRecord], compression: str = "",
                   custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping (as a dict ready for YAML)."""
    counted = [f for f in files if f.message_count]
    start = min((f.start_ns for f in counted), default=0)
    end = max((f.end_ns for f in counted), default=0)
    total = sum(f.message_count for f in files)
    start, duration = _span(start, end, total)
    info = {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                "offered_qos_profiles": list(t.offered_qos_profiles),
                "type_description_hash": t.type_description_hash},
             "message_count": t.message_count}
            for t in topics],
        # MCAP compresses chunks inside the file; rosbag2 then leaves these empty.
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {"path": f.path,
             "starting_time": {"nanoseconds_since_epoch": _span(f.start_ns, f.end_ns, f.message_count)[0]},
             "duration": {"nanoseconds": _span(f.start_ns, f.end_ns, f.message_count)[1]},
             "message_count": f.message_count}
            for f in files],
        "custom_data": dict(custom_data or {}),
        "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
    }
    if compression:
        info["custom_data"].setdefault("mcap_chunk_compression", compression)
    return info


def dump_metadata(info: dict[str, Any]) -> str:
    return yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False,
                          sort_keys=False)


def write_metadata(folder: Path, info: dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(folder) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(dump_metadata(info))
    os.replace(tmp, path)
    return path


def read_metadata(folder: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag folder; ValueError if absent."""
    path = Path(folder) / METADATA_FILE
    if not path.is_file():
        raise ValueError(f"bag folder {folder} has no {METADATA_FILE}")
    data = yaml.safe_load(path.read_text()) or {}
    info = data.get("rosbag2_bagfile_information")
    if not isinstance(info, dict):
        raise ValueError(f"{path} has no rosbag2_bagfile_information mapping")
    return info

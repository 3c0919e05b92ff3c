"""The bag writer: rosbag2-layout folders of MCAP files (profile ``ros2``) plus ``metadata.yaml``.

``BagWriter(folder)`` creates ``folder/`` and writes ``folder/<name>_0.mcap`` (``<name>`` = the
folder's name), splitting to ``<name>_1.mcap``... by size or duration. Each file has one schema
per message type (``pkg/msg/Type``, encoding ``ros2msg``, the full definition text) and one
channel per topic (encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``).

Crash safety: messages collect in the chunk in progress, which is written to the file when it
holds ``chunk_size`` bytes or when ``max_chunk_interval`` seconds have passed since the chunk's
first message, whichever is first, and the file is flushed then, so the chunk is in the kernel. A
SIGKILL therefore loses at most the chunk in progress; ``car bag recover`` rebuilds the index,
summary and ``metadata.yaml`` from every complete chunk.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from car_bag import metadata as md
from car_bag import qos as qos_yaml
from car_bag import schemas

COMPRESSIONS = ("none", "lz4", "zstd")
#: a Message record costs 31 bytes besides its data (opcode, length, channel, seq, two times)
MESSAGE_OVERHEAD = 31
LIBRARY = "car_like_robot bag writer"


def compression_type(name: str) -> CompressionType:
    """``none|lz4|zstd`` -> the mcap CompressionType; ValueError if unknown or not installed."""
    name = (name or "none").lower()
    if name not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {name!r}")
    if name == "lz4":
        try:
            import lz4.frame  # noqa: F401
        except ImportError:
            raise ValueError("compression 'lz4' needs the lz4 package, which is not installed") from None
        return CompressionType.LZ4
    if name == "zstd":
        try:
            import zstandard  # noqa: F401
        except ImportError:
            raise ValueError("compression 'zstd' needs the zstandard package, which is not installed; "
                             "use 'lz4' or 'none'") from None
        return CompressionType.ZSTD
    return CompressionType.NONE


@dataclass
class _Topic:
    record: md.TopicRecord
    channel_id: int = -1


@dataclass
class _File:
    path: Path
    stream: Any
    writer: Writer
    record: md.FileRecord
    schema_ids: dict[str, int] = field(default_factory=dict)
    channel_ids: dict[str, int] = field(default_factory=dict)


class BagWriter:
    """Write messages (already serialised CDR bytes) into a rosbag2 MCAP bag folder."""

    def __init__(self, folder: str | Path, *, chunk_size: int = 1 << 20,
                 max_chunk_interval: float = 1.0, max_bag_size: int = 0,
                 max_bag_duration: float = 0.0, compression: str = "none",
                 custom_data: dict[str, str] | None = None):
        if chunk_size < 1024:
            raise ValueError(f"chunk_size must be >= 1024 bytes, got {chunk_size}")
        if not 0.0 < max_chunk_interval < math.inf:
            raise ValueError(f"max_chunk_interval must be > 0 s, got {max_chunk_interval}")
        if max_bag_size < 0:
            raise ValueError(f"max_bag_size must be >= 0 bytes (0 = no split), got {max_bag_size}")
        if not 0 <= max_bag_duration < math.inf:
            raise ValueError(f"max_bag_duration must be >= 0 s (0 = no split), got {max_bag_duration}")
        self.compression_name = (compression or "none").lower()
        self._compression = compression_type(self.compression_name)
        # Every option is checked before the folder is created.
        self.folder = Path(folder)
        if self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise ValueError(f"output {self.folder} already exists and is not an empty folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"output {self.folder}: cannot create the folder ({exc.strerror or exc})") from None
        self.name = self.folder.name
        self.chunk_size = int(chunk_size)
        self.max_chunk_interval = float(max_chunk_interval)
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(max_bag_duration * 1e9)
        self.custom_data = dict(custom_data or {})
        self.topics: dict[str, _Topic] = {}
        self.files: list[md.FileRecord] = []
        self.chunks_written = 0
        self._file: _File | None = None
        self._pending_bytes = 0
        self._pending_since = 0.0
        self._closed = False
        self._open_file()

    # -- files ------------------------------------------------------------------------------
    def _open_file(self) -> None:
        index = len(self.files)
        path = self.folder / f"{self.name}_{index}.mcap"
        # Buffered; Writer.flush() at every chunk boundary pushes the chunk to the kernel.
        stream = open(path, "wb")
        writer = Writer(stream, chunk_size=1 << 62, compression=self._compression)
        writer.start(profile="ros2", library=LIBRARY)
        record = md.FileRecord(path=path.name)
        self.files.append(record)
        self._file = _File(path, stream, writer, record)
        for topic in self.topics.values():
            self._register(topic)
        self._flush_chunk()  # the header, schemas and channels reach the disk at once

    def _register(self, topic: _Topic) -> None:
        f = self._file
        assert f is not None
        rec = topic.record
        if rec.type not in f.schema_ids:
            f.schema_ids[rec.type] = f.writer.register_schema(
                name=rec.type, encoding="ros2msg",
                data=schemas.message_definition(rec.type).encode())
        f.channel_ids[rec.name] = f.writer.register_channel(
            topic=rec.name, message_encoding="cdr", schema_id=f.schema_ids[rec.type],
            metadata={"offered_qos_profiles": qos_yaml.dump_profiles(rec.offered_qos_profiles),
                      "topic_type_hash": rec.type_description_hash})
        self._pending_bytes += 64  # the channel record rides in the chunk in progress

    def _close_file(self) -> None:
        f = self._file
        if f is None:
            return
        self._file = None
        # rosbag2_storage_mcap reads this record for the metadata version (QoS format): the bare
        # BagMetadata mapping, without the rosbag2_bagfile_information key.
        serialized = yaml.safe_dump(self._metadata(), default_flow_style=False, sort_keys=False)
        f.writer.add_metadata("rosbag2", {"serialized_metadata": serialized})
        f.writer.finish()
        f.stream.close()
        self._pending_bytes = 0

    def _flush_chunk(self) -> None:
        if self._file is not None:
            self._file.writer.flush()
            if self._pending_bytes:
                self.chunks_written += 1
        self._pending_bytes = 0

    # -- public -----------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, offered_qos_profiles: list[dict] | None = None,
                  type_hash: str | None = None) -> None:
        """Declare a topic (idempotent). ``offered_qos_profiles``: rosbag2 v9 profile dicts."""
        if self._closed:
            raise ValueError("the bag is closed")
        if name in self.topics:
            return
        full = schemas.full_type_name(type_name)
        schemas.message_definition(full)  # fail now, not at the first message
        record = md.TopicRecord(name=name, type=full,
                                offered_qos_profiles=list(offered_qos_profiles or []),
                                type_description_hash=type_hash or schemas.type_hash(full))
        topic = _Topic(record)
        self.topics[name] = topic
        self._register(topic)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None,
              sequence: int = 0) -> None:
        """Append one serialised message. ``log_time_ns`` is the arrival time (node clock)."""
        f = self._file
        if f is None:
            raise ValueError("the bag is closed")
        entry = self.topics.get(topic)
        if entry is None:
            raise ValueError(f"topic {topic!r} was not added to the bag")
        rec = f.record
        if rec.message_count and self._should_split(log_time_ns):
            self._close_file()
            self._open_file()
            f = self._file
            rec = f.record
        f.writer.add_message(channel_id=f.channel_ids[topic], log_time=log_time_ns, data=data,
                             publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                             sequence=sequence & 0xFFFFFFFF)
        if rec.message_count == 0:
            rec.start_ns = rec.end_ns = log_time_ns
        elif log_time_ns < rec.start_ns:
            rec.start_ns = log_time_ns
        elif log_time_ns > rec.end_ns:
            rec.end_ns = log_time_ns
        rec.message_count += 1
        entry.record.message_count += 1
        now = time.monotonic()
        if self._pending_bytes == 0:
            self._pending_since = now
        self._pending_bytes += len(data) + MESSAGE_OVERHEAD
        if self._pending_bytes >= self.chunk_size or now - self._pending_since >= self.max_chunk_interval:
            self._flush_chunk()

    def _should_split(self, log_time_ns: int) -> bool:
        f = self._file
        if self.max_bag_size and f.stream.tell() + self._pending_bytes >= self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns and log_time_ns - f.record.start_ns >= self.max_bag_duration_ns)

    def flush_if_due(self) -> bool:
        """Write the chunk in progress if it is older than ``max_chunk_interval`` (call from a
        timer so a quiet topic still reaches the disk). Returns whether a chunk was written."""
        if self._pending_bytes and time.monotonic() - self._pending_since >= self.max_chunk_interval:
            self._flush_chunk()
            return True
        return False

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    def _metadata(self) -> dict[str, Any]:
        return md.build_metadata([t.record for t in self.topics.values()], self.files,
                                 compression="" if self.compression_name == "none" else self.compression_name,
                                 custom_data=self.custom_data)

    def close(self) -> Path:
        """Finish the current file (chunk, index, summary) and write ``metadata.yaml``."""
        if not self._closed:
            self._closed = True
            self._close_file()
            md.write_metadata(self.folder, self._metadata())
        return self.folder / md.METADATA_FILE

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

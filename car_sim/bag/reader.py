"""Read bags written by :mod:`car_sim.bag.writer` (or by rosbag2 with the MCAP storage).

``open_bag(path)`` accepts a bag folder (``metadata.yaml`` + ``*.mcap``) or a single ``.mcap``
file. ``iter_messages`` yields :class:`BagMessage` in log-time order across all files of the bag;
``deserialize`` turns one into its rclpy message object.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from mcap.reader import make_reader

from car_sim.bag import metadata as md
from car_sim.bag import qos as qos_yaml
from car_sim.bag import schemas


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int = 0


@dataclass
class TopicInfo:
    name: str
    type: str
    encoding: str
    message_count: int = 0
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""


def mcap_files_in(folder: Path) -> list[Path]:
    """The ``.mcap`` files of a bag folder in split order (``NAME_0``, ``NAME_1``, ...)."""
    def split_index(p: Path) -> tuple[int, str]:
        tail = p.stem.rsplit("_", 1)[-1]
        return (int(tail) if tail.isdigit() else 1 << 30, p.name)

    return sorted(folder.glob("*.mcap"), key=split_index)


def bag_files(path: str | Path) -> list[Path]:
    """The MCAP files of a bag, in split order; ValueError if there are none."""
    path = Path(path)
    if path.is_file():
        if path.suffix != ".mcap":
            raise ValueError(f"{path} is not an .mcap file")
        return [path]
    if not path.is_dir():
        raise ValueError(f"bag {path} does not exist")
    files: list[Path] = []
    if (path / md.METADATA_FILE).is_file():
        try:
            info = md.read_metadata(path)
            files = [path / p for p in info.get("relative_file_paths") or [] if (path / p).is_file()]
        except ValueError:
            files = []
    if not files:
        files = mcap_files_in(path)
    if not files:
        raise ValueError(f"bag folder {path} holds no .mcap file")
    return files


def _file_messages(path: Path, topics: set[str] | None, start_ns: int | None,
                   end_ns: int | None) -> Iterator[tuple[int, int, BagMessage]]:
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        order = 0
        for schema, channel, message in reader.iter_messages(
                topics=sorted(topics) if topics is not None else None,
                starting_at=start_ns, ending_before=end_ns, log_time_order=True):
            order += 1
            yield (message.log_time, order, BagMessage(
                topic=channel.topic, type=schema.name if schema else "", data=bytes(message.data),
                log_time_ns=message.log_time, publish_time_ns=message.publish_time,
                sequence=message.sequence))


def iter_messages(path: str | Path, topics: Iterable[str] | None = None,
                  start_ns: int | None = None, end_ns: int | None = None) -> Iterator[BagMessage]:
    """Every message of the bag (optionally only ``topics``, log time in [start, end)) in
    log-time order."""
    wanted = set(topics) if topics is not None else None
    streams = [_file_messages(p, wanted, start_ns, end_ns) for p in bag_files(path)]
    if len(streams) == 1:
        for _, _, message in streams[0]:
            yield message
        return
    # Files of a split bag follow one another; merging also handles overlap. The file index
    # keeps ties stable.
    def tag(index: int, stream):
        for log_time, order, message in stream:
            yield (log_time, index, order, message)

    tagged = [tag(i, s) for i, s in enumerate(streams)]
    for _, _, _, message in heapq.merge(*tagged, key=lambda item: item[:3]):
        yield message


def topics(path: str | Path) -> dict[str, TopicInfo]:
    """The topics of a bag with their types, encodings, QoS offers and message counts."""
    found: dict[str, TopicInfo] = {}
    for file in bag_files(path):
        with open(file, "rb") as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            if summary is None:
                raise ValueError(f"{file} has no summary (recorder killed?): run 'car bag recover'")
            add_summary_topics(summary, found)
    return found


def add_summary_topics(summary: Any, found: dict[str, TopicInfo]) -> None:
    """Add the channels of one MCAP file's summary to ``found``, by topic, summing message counts
    (a topic split over several files appears once)."""
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    for channel_id, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        info = found.get(channel.topic)
        if info is None:
            info = found[channel.topic] = TopicInfo(
                name=channel.topic, type=schema.name if schema else "",
                encoding=channel.message_encoding,
                offered_qos_profiles=qos_yaml.load_profiles(channel.metadata.get("offered_qos_profiles", "")),
                type_hash=channel.metadata.get("topic_type_hash", ""))
        info.message_count += int(counts.get(channel_id, 0))


def deserialize(message: BagMessage):
    """The rclpy message object of a :class:`BagMessage` (CDR through rclpy's typesupport)."""
    from rclpy.serialization import deserialize_message
    return deserialize_message(message.data, schemas.message_class(message.type))


def read_messages(path: str | Path, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[BagMessage, Any]]:
    """``(BagMessage, deserialised message)`` pairs in log-time order."""
    from rclpy.serialization import deserialize_message
    classes: dict[str, Any] = {}
    for message in iter_messages(path, topics):
        cls = classes.get(message.type)
        if cls is None:
            cls = classes[message.type] = schemas.message_class(message.type)
        yield message, deserialize_message(message.data, cls)

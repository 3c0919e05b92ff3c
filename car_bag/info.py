"""``car bag info``: what a bag holds, read from the MCAP summaries (not from metadata.yaml)."""
from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from mcap.reader import make_reader

from car_bag.reader import BagError, bag_files, damaged, one_line


@dataclass
class TopicSummary:
    name: str
    type: str
    encoding: str
    message_count: int = 0


@dataclass
class FileSummary:
    path: str
    size_bytes: int
    message_count: int
    start_ns: int
    end_ns: int


@dataclass
class BagInfo:
    path: str
    files: list[FileSummary] = field(default_factory=list)
    topics: dict[str, TopicSummary] = field(default_factory=dict)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns if self.message_count else 0

    @property
    def size_bytes(self) -> int:
        return sum(f.size_bytes for f in self.files)


def bag_info(path: str | Path) -> BagInfo:
    """Files, start, end, duration and per-topic type, count and encoding of a bag."""
    info = BagInfo(path=str(path))
    starts, ends = [], []
    for file in bag_files(path):  # BagError (one line) for a bag that is not whole
        try:
            _add_file(info, file, starts, ends)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - a summary without CRC can still hold nonsense
            raise damaged(path, [f"{file}: damaged summary ({type(exc).__name__}: {one_line(exc)})"]) from None
    info.start_ns = min(starts, default=0)
    info.end_ns = max(ends, default=0)
    return info


def _add_file(info: BagInfo, file: Path, starts: list[int], ends: list[int]) -> None:
    """Add one checked file's summary (counts, span, topics) to ``info``."""
    with open(file, "rb") as stream:
        summary = make_reader(stream).get_summary()
    stats = summary.statistics
    info.files.append(FileSummary(file.name, file.stat().st_size, stats.message_count,
                                  stats.message_start_time, stats.message_end_time))
    if stats.message_count:
        starts.append(stats.message_start_time)
        ends.append(stats.message_end_time)
    info.message_count += stats.message_count
    for cid, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        topic = info.topics.setdefault(channel.topic, TopicSummary(
            channel.topic, schema.name if schema else "", channel.message_encoding))
        topic.message_count += int(stats.channel_message_counts.get(cid, 0))


def _time(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f UTC")
    return f"{stamp} ({ns / 1e9:.9f} s)"


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def format_info(info: BagInfo) -> str:
    lines = [
        f"Files:             {', '.join(f.path for f in info.files)}",
        f"Bag size:          {_size(info.size_bytes)}",
        "Storage id:        mcap",
        f"Duration:          {info.duration_ns / 1e9:.9f} s",
        f"Start:             {_time(info.start_ns)}",
        f"End:               {_time(info.end_ns)}",
        f"Messages:          {info.message_count}",
        f"Topic information: {len(info.topics)} topics",
    ]
    width = max((len(t) for t in info.topics), default=0)
    for topic in sorted(info.topics.values(), key=lambda t: t.name):
        lines.append(f"  {topic.name:<{width}}  type: {topic.type} | count: {topic.message_count} | "
                     f"encoding: {topic.encoding}")
    if len(info.files) > 1:
        lines.append("Files:")
        for f in info.files:
            lines.append(f"  {f.path}: {f.message_count} messages, {_size(f.size_bytes)}, "
                         f"{(f.end_ns - f.start_ns) / 1e9 if f.message_count else 0.0:.3f} s")
    return "\n".join(lines)

"""Read bags written by :mod:`car_bag.writer` (or by rosbag2 with the MCAP storage).

``open_bag(path)`` accepts a bag folder (``metadata.yaml`` + ``*.mcap``) or a single ``.mcap``
file. ``iter_messages`` yields :class:`BagMessage` in log-time order across all files of the bag;
``deserialize`` turns one into its rclpy message object.

A bag that cannot be read as it is (empty, cut, not MCAP, bit-flipped, a folder without a
readable ``metadata.yaml``, the file a killed recorder leaves) raises :class:`BagError`: a
``ValueError`` whose text is one line naming the file, what is wrong, and ``car bag recover``.
Every entry point checks the whole bag (magic, footer, summary and its CRC, metadata.yaml) before
it yields anything, and chunks are read with their CRC checked, so a damaged chunk met later is
a BagError too, never a raw mcap, struct or decompression exception.

A file without a summary (the recorder was killed) is refused rather than scanned: its tail is
a half-written chunk, a scan of a long run reads the whole file at every ``info``, and
``car bag recover`` keeps every complete chunk of it (the original beside it), after which
info, export and play agree with ``metadata.yaml``.
"""
from __future__ import annotations

import heapq
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import MAGIC_SIZE, StreamReader

from car_bag import metadata as md
from car_bag import qos as qos_yaml
from car_bag import schemas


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


MCAP_MAGIC = b"\x89MCAP0\r\n"
#: footer record: opcode (1), length (8), summary_start (8), summary_offset_start (8), crc (4)
FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4


class BagError(ValueError):
    """A bag that cannot be read as it is; the text is one line (file, what is wrong, what to do)."""


def one_line(text: object) -> str:
    """``text`` with its whitespace (newlines of YAML or mcap errors) folded into single spaces."""
    return " ".join(str(text).split())


def _exception_text(exc: BaseException) -> str:
    text = one_line(exc)
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def damaged(bag: str | Path, problems: Iterable[str]) -> BagError:
    """The BagError of a bag with ``problems``, pointing to ``car bag recover``."""
    return BagError(f"{'; '.join(problems)}; run 'car bag recover {bag}'")


def mcap_problem(path: Path) -> str | None:
    """What is wrong with one MCAP file (``"<file>: <problem>"``), or None if it is whole:
    MCAP magic at both ends, a footer, a summary whose CRC matches."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as stream:
            head = stream.read(MAGIC_SIZE)
            if size == 0:
                return f"{path}: empty file (0 bytes)"
            if head != MCAP_MAGIC:
                return f"{path}: not an MCAP file (no MCAP magic at its start)"
            if size < 2 * MAGIC_SIZE + FOOTER_RECORD_SIZE:
                return f"{path}: cut at {size} bytes, inside the MCAP header"
            stream.seek(size - MAGIC_SIZE)
            if stream.read(MAGIC_SIZE) != MCAP_MAGIC:
                return (f"{path}: no footer or summary (cut at {size} bytes: the recorder was killed "
                        "or the file is incomplete)")
            return _summary_problem(path, stream, size)
    except OSError as exc:
        return f"{path}: cannot be read ({exc.strerror or _exception_text(exc)})"


def _summary_problem(path: Path, stream, size: int) -> str | None:
    stream.seek(size - MAGIC_SIZE - FOOTER_RECORD_SIZE)
    try:
        footer = next(StreamReader(stream, skip_magic=True).records)
    except Exception as exc:  # noqa: BLE001 - any garbled footer
        return f"{path}: damaged footer ({_exception_text(exc)})"
    if not isinstance(footer, Footer):
        return f"{path}: damaged footer (found {type(footer).__name__} where the footer belongs)"
    if footer.summary_start == 0:
        return f"{path}: no summary (the file was written without an index)"
    if not MAGIC_SIZE <= footer.summary_start < size - MAGIC_SIZE - FOOTER_RECORD_SIZE:
        return f"{path}: damaged footer (summary offset {footer.summary_start} outside the file)"
    if footer.summary_crc:
        stream.seek(footer.summary_start)
        covered = stream.read(size - MAGIC_SIZE - 4 - footer.summary_start)
        if zlib.crc32(covered) != footer.summary_crc:
            return f"{path}: damaged summary (CRC mismatch)"
    try:
        stream.seek(0)
        summary = make_reader(stream).get_summary()
    except Exception as exc:  # noqa: BLE001 - a summary that parses to nonsense
        return f"{path}: damaged summary ({_exception_text(exc)})"
    if summary is None or summary.statistics is None:
        return f"{path}: no summary statistics (the file was written without an index)"
    return None


def _metadata_files(path: Path) -> tuple[list[Path], str | None]:
    """The files ``metadata.yaml`` lists, and what is wrong with it (None if nothing)."""
    meta = path / md.METADATA_FILE
    if not meta.is_file():
        return [], f"bag folder {path} has no {md.METADATA_FILE}"
    try:
        info = md.read_metadata(path)
        names = info.get("relative_file_paths")
        if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
            return [], f"{meta}: no relative_file_paths list"
    except Exception as exc:  # noqa: BLE001 - YAML errors, unreadable file
        return [], f"{meta}: {_yaml_problem(exc)}"
    missing = [n for n in names if not (path / n).is_file()]
    if missing:
        return [], f"{meta}: lists {', '.join(missing)}, which is not in the folder"
    return [path / n for n in names], None


def _yaml_problem(exc: Exception) -> str:
    mark = getattr(exc, "problem_mark", None)
    if mark is not None:
        return f"not valid YAML ({one_line(getattr(exc, 'problem', '') or '')} at line {mark.line + 1}, " \
               f"column {mark.column + 1})"
    return f"unreadable ({_exception_text(exc)})"


def bag_files(path: str | Path) -> list[Path]:
    """The MCAP files of a bag, in split order, each checked whole (see :func:`mcap_problem`);
    BagError (one line) if the bag does not exist or cannot be read as it is."""
    path = Path(path)
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path} is not an .mcap file (a bag is a folder or an .mcap file)")
        files, problems = [path], []
    elif path.is_dir():
        files, problem = _metadata_files(path)
        problems = [problem] if problem else []
        if not files:
            files = mcap_files_in(path)
        if not files:
            raise BagError(f"bag folder {path} holds no .mcap file")
    else:
        raise BagError(f"bag {path} does not exist")
    problems += [p for p in map(mcap_problem, files) if p]
    if problems:
        raise damaged(path, problems)
    return files


def _file_messages(path: Path, topics: set[str] | None, start_ns: int | None,
                   end_ns: int | None, bag: Path) -> Iterator[tuple[int, int, BagMessage]]:
    """The messages of one (checked) file; a chunk that does not read back whole (CRC,
    decompression, framing) raises BagError naming the file."""
    with open(path, "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        order = 0
        messages = reader.iter_messages(topics=sorted(topics) if topics is not None else None,
                                        starting_at=start_ns, ending_before=end_ns, log_time_order=True)
        while True:
            try:
                item = next(messages, None)
            except Exception as exc:  # noqa: BLE001 - mcap, struct, lz4/zstd, KeyError...
                raise damaged(bag, [f"{path}: damaged chunk after {order} messages "
                                    f"({_exception_text(exc)})"]) from None
            if item is None:
                return
            schema, channel, message = item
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
    streams = [_file_messages(p, wanted, start_ns, end_ns, Path(path)) for p in bag_files(path)]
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
        try:
            with open(file, "rb") as stream:
                add_summary_topics(make_reader(stream).get_summary(), found)
        except Exception as exc:  # noqa: BLE001 - a summary without CRC can still hold nonsense
            raise damaged(path, [f"{file}: damaged summary ({_exception_text(exc)})"]) from None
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


def _deserialize(message: BagMessage, cls: Any, bag: str | Path | None = None) -> Any:
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(message.data, cls)
    except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError on bad CDR
        where = f"bag {bag}: " if bag is not None else ""
        raise BagError(f"{where}message on {message.topic} at log time {message.log_time_ns} ns is "
                       f"not a valid {message.type} ({_exception_text(exc)})") from None


def deserialize(message: BagMessage):
    """The rclpy message object of a :class:`BagMessage` (CDR through rclpy's typesupport);
    BagError if its bytes are not that type."""
    return _deserialize(message, schemas.message_class(message.type))


def read_messages(path: str | Path, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[BagMessage, Any]]:
    """``(BagMessage, deserialised message)`` pairs in log-time order."""
    classes: dict[str, Any] = {}
    for message in iter_messages(path, topics):
        cls = classes.get(message.type)
        if cls is None:
            try:
                cls = classes[message.type] = schemas.message_class(message.type)
            except ValueError as exc:
                raise BagError(f"bag {path}: topic {message.topic}: {one_line(exc)}") from None
        yield message, _deserialize(message, cls, path)

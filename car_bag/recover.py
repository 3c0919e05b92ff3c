"""``car bag recover``: turn the MCAP file of a killed recorder into a complete bag.

A recorder killed with SIGKILL leaves a file that ends inside (or right after) the chunk in
progress: no message index for it, no summary, no footer, and no ``metadata.yaml``. Recovery
reads the file record by record, keeps every schema, channel and complete chunk (a chunk whose
record is whole and whose CRC matches), stops at the first incomplete or corrupt record, and
writes those messages into a fresh, fully indexed MCAP file (same chunking, compression and
profile). The original is kept beside it as ``<file>.truncated``; ``metadata.yaml`` is rebuilt
from every file of the bag.

What is lost is exactly the chunk in progress at the kill: the writer bounds it by
``chunk_size`` bytes and ``max_chunk_interval`` seconds (see car_bag.writer). A chunk whose
CRC does not match (a bit flip) but whose record is whole is skipped, and reading goes on.

A file with nothing valid in it (empty, not MCAP, cut inside its MCAP header) is refused with a
BagError (one line, ``car bag recover`` exits 2) and left untouched; so is a folder holding one.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from car_bag import metadata as md
from car_bag import qos as qos_yaml
from car_bag.reader import MCAP_MAGIC, BagError, TopicInfo, add_summary_topics, mcap_files_in, mcap_problem, one_line
from car_bag.writer import LIBRARY

DATA_END_REASON = "end of the data section"


@dataclass
class RecoveryResult:
    path: Path
    recovered: bool                     # False if the file was already complete
    messages: int = 0
    chunks: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    first_log_time_ns: int = 0
    last_log_time_ns: int = 0
    valid_bytes: int = 0                # bytes of the original up to the last whole record
    discarded_bytes: int = 0            # trailing bytes of the incomplete record(s)
    skipped_chunks: int = 0             # whole chunk records whose content did not check (CRC)
    stop_reason: str = ""

    def note(self) -> str:
        if not self.recovered:
            return f"{self.path.name}: complete, nothing to recover ({self.messages} messages)"
        topics = ", ".join(f"{t} {n}" for t, n in sorted(self.per_topic.items()))
        skipped = (f"; skipped {self.skipped_chunks} damaged chunks (CRC mismatch)"
                   if self.skipped_chunks else "")
        return (f"{self.path.name}: recovered {self.messages} messages in {self.chunks} complete "
                f"chunks ({topics}){skipped}; last log time {self.last_log_time_ns} ns; discarded the last "
                f"{self.discarded_bytes} bytes ({self.stop_reason})." + (
                    "" if self.reached_data_end else
                    " Messages that were still in the recorder's chunk in progress when it died never "
                    "reached the file and are lost (at most chunk_size bytes or max_chunk_interval "
                    "seconds of messages)."))

    @property
    def reached_data_end(self) -> bool:
        """The whole data section was read (the damage was in the summary, footer or a chunk)."""
        return self.stop_reason.startswith(DATA_END_REASON)


def is_complete(path: Path) -> bool:
    """True if the MCAP file was closed cleanly (footer, summary whose CRC matches) and every
    record, chunks with their CRC, reads back."""
    if mcap_problem(Path(path)) is not None:
        return False
    try:
        with open(path, "rb") as stream:
            for _ in StreamReader(stream, validate_crcs=True).records:
                pass
    except Exception:  # noqa: BLE001 - any damaged record
        return False
    return True


def check_recoverable(path: Path) -> None:
    """BagError unless ``path`` starts with the MCAP magic and a whole Header record (else there
    is nothing valid to recover)."""
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(MCAP_MAGIC))
            if not head:
                raise BagError(f"{path}: empty file (0 bytes): nothing to recover")
            if head != MCAP_MAGIC:
                raise BagError(f"{path}: not an MCAP file (no MCAP magic at its start): nothing to recover")
            stream.seek(0)
            first = next(StreamReader(stream).records)
    except OSError as exc:
        raise BagError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - cut or garbled header
        raise BagError(f"{path}: no whole MCAP header ({type(exc).__name__}: {one_line(exc)}): "
                       "nothing to recover") from None
    if not isinstance(first, Header):
        raise BagError(f"{path}: no MCAP header after the magic (found {type(first).__name__}): "
                       "nothing to recover")


def _compression_of(name: str) -> CompressionType:
    return {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}.get(name, CompressionType.NONE)


def recover_file(path: str | Path, keep_original: bool = True) -> RecoveryResult:
    """Rebuild ``path`` in place from its complete records (no-op if it is already complete)."""
    path = Path(path)
    check_recoverable(path)
    if is_complete(path):
        with open(path, "rb") as stream:
            stats = make_reader(stream).get_summary().statistics
        return RecoveryResult(path, recovered=False, messages=stats.message_count if stats else 0)
    size = path.stat().st_size
    result = RecoveryResult(path, recovered=True)
    tmp = path.with_name(path.name + ".recovering")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as src:
        reader = StreamReader(src, emit_chunks=True)
        records = reader.records
        out = None
        writer: Writer | None = None
        new_schema: dict[int, int] = {}
        new_channel: dict[int, int] = {}
        profile = "ros2"

        def ensure_writer(compression: str) -> Writer:
            nonlocal out, writer
            if writer is None:
                out = open(tmp, "wb")
                writer = Writer(out, chunk_size=1 << 20, compression=_compression_of(compression))
                writer.start(profile=profile, library=LIBRARY + " (recovered)")
            return writer

        def emit(record, compression: str) -> None:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                w = ensure_writer(compression)
                channel = channels.get(record.channel_id)
                if channel is None:
                    return
                if channel.schema_id not in new_schema and channel.schema_id in schemas:
                    s = schemas[channel.schema_id]
                    new_schema[channel.schema_id] = w.register_schema(s.name, s.encoding, s.data)
                if record.channel_id not in new_channel:
                    new_channel[record.channel_id] = w.register_channel(
                        channel.topic, channel.message_encoding,
                        new_schema.get(channel.schema_id, 0), dict(channel.metadata))
                w.add_message(new_channel[record.channel_id], record.log_time, record.data,
                              record.publish_time, record.sequence)
                if result.messages == 0 or record.log_time < result.first_log_time_ns:
                    result.first_log_time_ns = record.log_time
                result.messages += 1
                result.per_topic[channel.topic] = result.per_topic.get(channel.topic, 0) + 1
                result.last_log_time_ns = max(result.last_log_time_ns, record.log_time)

        try:
            for record in records:
                if isinstance(record, Header):
                    profile = record.profile or "ros2"
                elif isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception:  # noqa: BLE001 - whole record, damaged content: skip it
                        result.skipped_chunks += 1
                        result.valid_bytes = reader._stream.count
                        continue
                    for item in inner:
                        emit(item, record.compression)
                    result.chunks += 1
                elif isinstance(record, (DataEnd, Footer)):
                    result.stop_reason = f"{DATA_END_REASON}: the old summary and footer, rebuilt"
                    break
                else:
                    emit(record, "")
                result.valid_bytes = reader._stream.count  # position after the last whole record
            else:
                result.stop_reason = result.stop_reason or "end of file"
        except Exception as exc:  # EndOfFile or a garbled length: the incomplete tail
            result.stop_reason = (
                f"incomplete record at byte {result.valid_bytes} ({type(exc).__name__})"
                if result.valid_bytes < size else "the file ends after its last whole record, without footer")
        ensure_writer("")
        # Schemas/channels that never carried a message are kept too.
        for cid, channel in channels.items():
            if cid not in new_channel:
                if channel.schema_id not in new_schema and channel.schema_id in schemas:
                    s = schemas[channel.schema_id]
                    new_schema[channel.schema_id] = writer.register_schema(s.name, s.encoding, s.data)
                new_channel[cid] = writer.register_channel(
                    channel.topic, channel.message_encoding, new_schema.get(channel.schema_id, 0),
                    dict(channel.metadata))
        writer.add_metadata("rosbag2", {"serialized_metadata": _serialized_metadata(
            path.name, channels, schemas, result)})
        writer.finish()
        out.close()
    result.discarded_bytes = max(0, size - result.valid_bytes)
    if keep_original:
        _keep_beside(path, path.with_name(path.name + ".truncated"))
    os.replace(tmp, path)  # atomic: the bag's file is the old one or the recovered one, never absent
    return result


def _keep_beside(path: Path, backup: Path) -> None:
    """Keep the damaged ``path`` as ``backup`` (a hard link, else a copy), ``path`` staying in place."""
    backup.unlink(missing_ok=True)
    try:
        os.link(path, backup)
    except OSError:
        import shutil
        shutil.copy2(path, backup)


def _serialized_metadata(name: str, channels: dict[int, Channel], schemas: dict[int, Schema],
                         result: RecoveryResult) -> str:
    """The "rosbag2" metadata record of a recovered file (rosbag2 reads its version, 9)."""
    import yaml
    topics = []
    for channel in channels.values():
        schema = schemas.get(channel.schema_id)
        topics.append(md.TopicRecord(
            name=channel.topic, type=schema.name if schema else "",
            serialization_format=channel.message_encoding,
            offered_qos_profiles=qos_yaml.load_profiles(channel.metadata.get("offered_qos_profiles", "")),
            type_description_hash=channel.metadata.get("topic_type_hash", ""),
            message_count=result.per_topic.get(channel.topic, 0)))
    first = result.first_log_time_ns if result.messages else 0
    files = [md.FileRecord(name, first, result.last_log_time_ns, result.messages)]
    return yaml.safe_dump(md.build_metadata(topics, files), default_flow_style=False, sort_keys=False)


def rebuild_metadata(folder: str | Path) -> Path:
    """Write ``metadata.yaml`` of a bag folder from the summaries of its MCAP files."""
    folder = Path(folder)
    files = mcap_files_in(folder)
    if not files:
        raise ValueError(f"bag folder {folder} holds no .mcap file")
    topics: dict[str, TopicInfo] = {}
    file_records: list[md.FileRecord] = []
    compression = ""
    for file in files:
        with open(file, "rb") as stream:
            summary = make_reader(stream).get_summary()
        if summary is None:
            raise ValueError(f"{file} is incomplete: recover it first")
        stats = summary.statistics
        for chunk_index in summary.chunk_indexes:
            compression = compression or chunk_index.compression
        add_summary_topics(summary, topics)
        count = stats.message_count if stats else 0
        file_records.append(md.FileRecord(
            path=file.name, start_ns=stats.message_start_time if count else 0,
            end_ns=stats.message_end_time if count else 0, message_count=count))
    records = [md.TopicRecord(name=t.name, type=t.type, serialization_format=t.encoding,
                              offered_qos_profiles=t.offered_qos_profiles, type_description_hash=t.type_hash,
                              message_count=t.message_count) for t in topics.values()]
    info = md.build_metadata(records, file_records, compression=compression)
    return md.write_metadata(folder, info)


def recover_bag(path: str | Path, keep_original: bool = True) -> list[RecoveryResult]:
    """Recover every incomplete MCAP file of a bag folder (or one file), then rebuild
    ``metadata.yaml``. Returns one result per file."""
    path = Path(path)
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path} is not an .mcap file (a bag is a folder or an .mcap file)")
        results = [recover_file(path, keep_original)]
        folder = path.parent
        if folder.name and path.stem.startswith(folder.name + "_"):
            rebuild_metadata(folder)
        return results
    if not path.is_dir():
        raise BagError(f"bag {path} does not exist")
    files = mcap_files_in(path)
    if not files:
        raise BagError(f"bag folder {path} holds no .mcap file: nothing to recover")
    for file in files:  # refuse before touching any file
        check_recoverable(file)
    results = [recover_file(f, keep_original) for f in files]
    rebuild_metadata(path)
    return results

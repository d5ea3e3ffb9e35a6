"""Writing and reading the run's rosbag2 (MCAP storage) with rosbags; no ROS runtime needed.

Bags are written atomically: into ``<dir>.partial`` first, renamed to ``<dir>`` when closed. A ``.partial``
directory left behind is a run that was killed before it could close its bag (it is never silently a bag).
Each bag's metadata.yaml carries ``custom_data``: ``edtsc.complete`` ("true" only when every per-step topic
holds one message per step), ``edtsc.steps``, and the run's settings.
"""

from __future__ import annotations

import os
import shutil
import struct
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import partial
from io import BytesIO
from itertools import chain
from pathlib import Path

from rosbags.rosbag2 import CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from edtsc_common.errors import BagError
from edtsc_common.topics import CONTRACT, Topic

_STAMP = struct.Struct("<iI")
# MCAP Message record header (mcap.dev/spec, opcode 0x05): opcode uint8, record length uint64, channel_id uint16,
# sequence uint32, log_time uint64, publish_time uint64; the record length counts the 22 bytes after the length
_MESSAGE_RECORD = struct.Struct("<BQHIQQ")
_MESSAGE_RECORD_FIELDS = 22
# rosbags' McapWriter closes a chunk once it holds more than 1 MiB (storage_mcap.McapWriter.write)
_CHUNK_LIMIT = 2**20


def _extend_chunk(chunk: PendingChunk, records: list[bytes], timestamp_ns: int) -> None:
    """Append records of time ``timestamp_ns`` to the pending chunk and widen its time range."""
    chunk.bio.write(b"".join(records))
    if timestamp_ns < chunk.message_start_time:
        chunk.message_start_time = timestamp_ns
    if timestamp_ns > chunk.message_end_time:
        chunk.message_end_time = timestamp_ns


def _widen_time_range(storage: McapWriter, writer: Writer, timestamp_ns: int) -> None:
    """The time ranges McapWriter.write and Writer.write keep (summary statistics, metadata.yaml); every message
    of one call has the same time, so once per call is once per message."""
    if timestamp_ns < storage.message_start_time:
        storage.message_start_time = timestamp_ns
    if timestamp_ns > storage.message_end_time:
        storage.message_end_time = timestamp_ns
    if timestamp_ns < writer.min_timestamp:
        writer.min_timestamp = timestamp_ns
    if timestamp_ns > writer.max_timestamp:
        writer.max_timestamp = timestamp_ns


def _close_chunk(storage: McapWriter) -> None:
    """rosbags' ``McapWriter.close_chunk``, record for record, with each channel's Message Index packed in one
    struct call: rosbags writes it one uint64 at a time, 10 ms for a 1 MiB chunk (15 us per step of a run).

    Records (mcap.dev/spec): Chunk (0x06: start, end, uncompressed size, CRC 0 as rosbags leaves it, compression,
    records), then one Message Index (0x07: channel id, (log time, offset) pairs) per channel, then the Chunk Index
    (0x08) kept for the summary section, exactly as rosbags builds it.
    """
    chunk = storage.chunk
    records = chunk.bio.getvalue()
    compressed = storage.compressor(records)
    compression = storage.compression.encode()
    compression_field = struct.pack("<I", len(compression)) + compression
    body = (struct.pack("<QQQI", chunk.message_start_time, chunk.message_end_time, len(records), 0)
            + compression_field + struct.pack("<Q", len(compressed)))
    out = storage.bio
    chunk_start = out.tell()
    out.write(struct.pack("<BQ", 0x06, len(body) + len(compressed)))
    out.write(body)
    out.write(compressed)
    chunk_end = out.tell()
    offsets: list[tuple[int, int]] = []
    for cid, entries in chunk.msgs.items():
        offsets.append((cid, out.tell()))
        index = struct.pack(f"<HI{2 * len(entries)}Q", cid, 16 * len(entries), *chain.from_iterable(entries))
        out.write(struct.pack("<BQ", 0x07, len(index)))
        out.write(index)
    chunk_index = BytesIO()
    chunk_index.write(struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time, chunk_start,
                                  chunk_end - chunk_start, 10 * len(offsets)))
    for cid, offset in offsets:
        chunk_index.write(struct.pack("<HQ", cid, offset))
    chunk_index.write(struct.pack("<Q", out.tell() - chunk_end))
    chunk_index.write(compression_field)
    chunk_index.write(struct.pack("<QQ", len(compressed), len(records)))
    storage.chunks.append(chunk_index)
    storage.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
_typestore: Typestore | None = None


def msg_definition_dir() -> Path:
    """Where the edtsc_msgs .msg files are: the installed share/ or the source checkout."""
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory("edtsc_msgs")) / "msg"
        if share.is_dir():
            return share
    except Exception:
        pass
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "src" / "edtsc_msgs" / "msg"
        if candidate.is_dir():
            return candidate
    raise BagError("edtsc_msgs: message definitions not found")


def typestore() -> Typestore:
    """ROS 2 Jazzy's standard types plus this project's messages, from their .msg files."""
    global _typestore
    if _typestore is None:
        store = get_typestore(Stores.ROS2_JAZZY)
        types: dict = {}
        for path in sorted(msg_definition_dir().glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"edtsc_msgs/msg/{path.stem}"))
        store.register(types)
        _typestore = store
    return _typestore


def cdr_stamp_ns(raw: bytes | memoryview) -> int:
    """Header stamp of a CDR-serialised message whose first field is a std_msgs/Header or a Time (all of ours)."""
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


def open_partial_writer(path: Path | str) -> tuple[Path, Path, Writer]:
    """(path, ``<path>.partial``, an open rosbags MCAP writer into the latter): the start of every atomic bag.

    An existing ``path`` is an error (a bag is never overwritten); a stale ``.partial`` is cleared.
    """
    path = Path(path)
    partial = path.with_name(path.name + ".partial")
    if path.exists():
        raise BagError(f"{path}: output bag already exists")
    if partial.exists():
        shutil.rmtree(partial)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = Writer(partial, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    return path, partial, writer


class BagRecorder:
    """Records raw CDR messages of the contract topics into ``path`` (MCAP), atomically.

    rosbags' ``Writer.write`` costs about 4 us a message (a list search for the connection, and the record built
    in a fresh BytesIO field by field); at 14 messages per 5 ms step that was a third of the in-process engine's
    time. :meth:`write` and :meth:`step_writer` append the very same Message record to rosbags' pending chunk with
    one struct.pack per message and one write per call, and keep the same bookkeeping (chunk index, time ranges;
    the channel statistics and message counts are counted here and handed over at close),
    so the file is byte for byte what rosbags would write (tests/bringup/test_bagio.py compares the two) while
    rosbags still writes everything else: header, schemas, channels, chunk and summary records, metadata.yaml.
    This leans on rosbags' McapWriter internals, hence the exact pin in requirements.lock.
    """

    def __init__(self, path: Path | str, *, topics: Iterable[Topic] = CONTRACT, custom: Mapping[str, str] = ()):
        self.path, self.partial, self._writer = open_partial_writer(path)
        store = typestore()
        self._connections = {t.name: self._writer.add_connection(t.name, t.msgtype, typestore=store) for t in topics}
        self._ids = {name: connection.id for name, connection in self._connections.items()}
        # messages per channel id, counted here and handed to rosbags' channel statistics and metadata at close
        self._written = [0] * (1 + max((c.id for c in self._connections.values()), default=0))
        self._step_writers: list[tuple[list[int], list[int]]] = []  # (channel ids, [steps]) of step_writer()s
        self._custom = dict(custom or {})
        self._closed = False
        self._storage = self._writer.storage
        self._storage.close_chunk = partial(_close_chunk, self._storage)  # also used by rosbags' own close()
        if self._writer.compression_mode != CompressionMode.NONE:  # the fast path writes uncompressed records
            raise BagError(f"{path}: BagRecorder writes uncompressed bags only")

    def write(self, topic: str, raw: bytes, timestamp_ns: int | None = None) -> None:
        """One message; its log and publish time are ``timestamp_ns`` (default: its header stamp)."""
        if timestamp_ns is None:
            timestamp_ns = cdr_stamp_ns(raw)
        self._append(timestamp_ns, ((topic, raw),))

    def step_writer(self, topic_names: Sequence[str]) -> Callable[[int, Sequence[bytes]], None]:
        """``write(stamp, raws)``: the messages of ``topic_names`` (one each, in that order) at one stamp, for a
        caller that records the same topics every step (the in-process engine).

        Of the Message records only the two times change from step to step, so each record is a constant prefix
        (opcode, length, channel, sequence), the step's packed times and the data. A step whose sizes differ from
        the last one's is planned afresh; one that would cross the chunk limit is written record by record, as
        :meth:`write` does.
        """
        names = tuple(topic_names)
        cids = [self._ids[name] for name in names]
        count = len(cids)
        times = struct.Struct("<QQ").pack
        storage = self._storage
        steps = [0]  # steps written through this writer: its messages' counts, added in by ``counts``
        self._step_writers.append((cids, steps))
        # per layout (the tuple of message sizes): the records' constant prefixes interleaved with placeholders
        # for the step's times and data, the records' offsets in the step's block, and the block's length
        sizes_now: tuple[int, ...] | None = None
        template: list = []
        offsets: list[int] = []
        length = 0
        # per chunk: each channel's Message Index list's append
        chunk_now = None
        appends: list = []

        def plan(sizes: tuple[int, ...]) -> None:
            nonlocal sizes_now, template, offsets, length
            template, offsets, position = [], [], 0
            for cid, size in zip(cids, sizes, strict=True):
                template += (struct.pack("<BQHI", 5, _MESSAGE_RECORD_FIELDS + size, cid, 0), None, None)
                offsets.append(position)
                position += _MESSAGE_RECORD.size + size
            sizes_now, length = sizes, position

        def write(timestamp_ns: int, raws: Sequence[bytes]) -> None:
            nonlocal chunk_now, appends
            sizes = tuple(map(len, raws))
            if sizes != sizes_now:
                plan(sizes)
            chunk = storage.chunk
            start = chunk.bio.tell()
            if start + length > _CHUNK_LIMIT:  # the chunk closes within this step: the general path
                self._append(timestamp_ns, zip(names, raws, strict=True))
                return
            if chunk is not chunk_now:
                chunk_now, appends = chunk, [chunk.msgs[cid].append for cid in cids]
            parts = template[:]
            parts[1::3] = (times(timestamp_ns, timestamp_ns),) * count
            parts[2::3] = raws
            for append, offset in zip(appends, offsets, strict=True):
                append((timestamp_ns, start + offset))
            steps[0] += 1
            _extend_chunk(chunk, parts, timestamp_ns)
            _widen_time_range(storage, self._writer, timestamp_ns)

        return write

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> messages written so far."""
        return dict(zip(self._ids, self._channel_counts(), strict=True))

    def _channel_counts(self) -> list[int]:
        """Messages per channel, in ``self._ids`` order: the per-message counts plus the step writers' steps."""
        written = list(self._written)
        for cids, steps in self._step_writers:
            for cid in cids:
                written[cid] += steps[0]
        return [written[cid] for cid in self._ids.values()]

    def _append(self, timestamp_ns: int, messages: Iterable[tuple[str, bytes]]) -> None:
        storage = self._storage
        ids = self._ids
        written = self._written
        pack = _MESSAGE_RECORD.pack
        record_size = _MESSAGE_RECORD.size
        chunk = storage.chunk
        index = chunk.msgs
        offset = chunk.bio.tell()
        parts: list[bytes] = []  # this chunk's new records, written in one call
        any_written = False
        for topic, raw in messages:
            cid = ids[topic]
            index[cid].append((timestamp_ns, offset))
            size = len(raw)
            parts.append(pack(5, _MESSAGE_RECORD_FIELDS + size, cid, 0, timestamp_ns, timestamp_ns))
            parts.append(raw)
            offset += record_size + size
            written[cid] += 1
            any_written = True
            if offset > _CHUNK_LIMIT:  # as McapWriter.write: a chunk closes after the record that crosses 1 MiB
                _extend_chunk(chunk, parts, timestamp_ns)
                storage.close_chunk()
                chunk = storage.chunk
                index = chunk.msgs
                offset = 0
                parts = []
        if not any_written:
            return
        if parts:
            _extend_chunk(chunk, parts, timestamp_ns)
        _widen_time_range(storage, self._writer, timestamp_ns)

    def missing(self, steps: int, topics: Iterable[Topic] = CONTRACT) -> dict[str, int]:
        """Per-step topics holding fewer than ``steps`` messages -> how many they hold."""
        counts = self.counts
        return {t.name: counts[t.name] for t in topics if t.per_step and t.name in counts and counts[t.name] < steps}

    def close(self, *, steps: int | None, extra: Mapping[str, str] = (),
              required: Iterable[Topic] | None = None) -> bool:
        """Finish the bag; returns whether it is complete: one message per step on every ``required`` topic
        (default: every per-step topic). ``edtsc.short_topics`` records every per-step topic holding fewer."""
        if self._closed:
            return False
        short = self.missing(steps) if steps is not None else {}
        required_names = {t.name for t in (required if required is not None else CONTRACT) if t.per_step}
        complete = steps is not None and not (set(short) & required_names)
        custom = {**self._custom, **dict(extra), "edtsc.complete": str(complete).lower(),
                  "edtsc.steps": str(steps if steps is not None else -1),
                  "edtsc.short_topics": ",".join(f"{k}={v}" for k, v in sorted(short.items())) or "none"}
        for key, value in custom.items():
            self._writer.set_custom_data(key, str(value))
        for cid, count in zip(self._ids.values(), self._channel_counts(), strict=True):
            # what rosbags would have counted message by message
            self._storage.channel_stats[cid] = self._writer.counts[cid] = count
        self._writer.close()
        os.replace(self.partial, self.path)
        self._closed = True
        return complete


def read_metadata(path: Path | str) -> dict:
    """The bag's metadata.yaml as a mapping (``rosbag2_bagfile_information``)."""
    path = Path(path)
    meta = path / "metadata.yaml"
    if not path.is_dir() or not meta.is_file():
        partial = path.with_name(path.name + ".partial")
        hint = f" ({partial.name} exists: that run was killed before closing its bag)" if partial.exists() else ""
        raise BagError(f"{path}: not a rosbag2 directory (no metadata.yaml){hint}")
    import yaml

    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise BagError(f"{meta}: unreadable metadata ({exc.__class__.__name__})") from exc
    return info


def custom_data(path: Path | str) -> dict[str, str]:
    """The run settings of the bag, as strings; {} when it has none.

    Read with YAML's BaseLoader: rosbags writes the values unquoted, so a safe_load would turn the recorded mode
    ``off`` into the boolean False. A bag written without custom data (``custom_data: null``, as a real car's
    recorder or rosbags leaves it) reads as {} (BaseLoader makes that null the string "null").
    """
    import yaml

    read_metadata(path)
    try:
        info = yaml.load((Path(path) / "metadata.yaml").read_text(), Loader=yaml.BaseLoader)
        custom = info["rosbag2_bagfile_information"].get("custom_data")
    except (OSError, KeyError, TypeError, AttributeError, yaml.YAMLError) as exc:
        raise BagError(f"{path}: unreadable metadata ({exc.__class__.__name__})") from exc
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def read_messages(path: Path | str, topic_names: Iterable[str] | None = None,
                  *, raw: bool = False) -> dict[str, list[tuple[int, object]]]:
    """Topic -> [(log time ns, message), ...] in log-time order; ``raw`` keeps the CDR bytes undecoded.

    Any failure to read (truncated or corrupt MCAP, unknown type) is a BagError naming the bag. So is a topic that
    yields fewer messages than metadata.yaml lists: rosbags' MCAP reader stops silently at a damaged record inside
    a chunk (api/bagdata.py, which checks the same for the replay), and a corrupt bag would read as a shorter run.
    """
    from rosbags.rosbag2 import Reader

    path = Path(path)
    info = read_metadata(path)
    wanted = set(topic_names) if topic_names is not None else None
    store = typestore()
    out: dict[str, list[tuple[int, object]]] = {}
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for connection in connections:
                out.setdefault(connection.topic, [])
            for connection, timestamp, data in reader.messages(connections=connections):
                value = bytes(data) if raw else store.deserialize_cdr(data, connection.msgtype)
                out[connection.topic].append((timestamp, value))
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"{path}: cannot read bag ({exc.__class__.__name__}: {str(exc).splitlines()[0][:120]})") from exc
    listed: dict[str, int] = {}
    try:
        for entry in info.get("topics_with_message_count") or ():
            name = str(entry["topic_metadata"]["name"])
            listed[name] = listed.get(name, 0) + int(entry["message_count"])
    except (KeyError, TypeError, ValueError) as exc:
        raise BagError(f"{path}: unreadable metadata ({exc.__class__.__name__}: topics_with_message_count)") from exc
    for topic, messages in sorted(out.items()):
        if topic in listed and len(messages) != listed[topic]:
            raise BagError(f"{path}: corrupt bag: {topic} has {len(messages)} readable messages, metadata.yaml "
                           f"lists {listed[topic]}")
    if wanted is not None:
        absent = sorted(wanted - set(out))
        if absent:
            raise BagError(f"{path}: missing topic(s) {', '.join(absent)}")
    return out

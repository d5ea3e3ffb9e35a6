"""A bag read once for replay, tuning and playback: its topics, raw CDR and decoded estimator inputs.

Reading goes through :mod:`edtsc_bringup.bagio` (metadata, run settings and every topic's message count checked
against metadata.yaml there); this module adds the topic map, the roles' types and the decoding.

Synchronisation (:func:`synchronize`, :func:`previous_step_values`) is the nodes' own: the same
``edtsc_common.stamp_sync.StampSynchronizer`` a StepNode hands its messages to, fed the recorded messages in
arrival (log-time) order. Feeding the cores the same sequence is what makes replay equal the nodes.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from edtsc_bringup.api.topic_map import ROLES, TopicMap
from edtsc_bringup.bagio import SourceConnection, custom_data, read_connections, topic_table
from edtsc_common.cdr import FastDeserializer
from edtsc_common.errors import BagError
from edtsc_common.stamp_sync import StampSynchronizer


@dataclass(frozen=True)
class Stream:
    """The messages of one NAME, in log-time order: log time and header stamp [ns], decoded signal, raw CDR."""

    topic: str
    log_ns: list[int]
    stamps: list[int]
    values: list[Any]


@dataclass
class RecordedBag:
    path: Path
    custom: dict[str, str]
    topic_map: TopicMap
    streams: dict[str, Stream]  # NAME -> stream, for every needed NAME and the optional ones the bag has
    connections: list[SourceConnection] = field(default_factory=list)
    raw: dict[int, list[tuple[int, bytes]]] = field(default_factory=dict)  # connection id -> [(log ns, CDR)]

    @property
    def recorded_steps(self) -> int | None:
        """custom_data edtsc.steps (the run's step count), None when not recorded."""
        try:
            steps = int(self.custom.get("edtsc.steps", ""))
        except ValueError:
            return None
        return steps if steps >= 0 else None

    @property
    def scenario(self) -> str | None:
        value = self.custom.get("edtsc.scenario")
        return None if value in (None, "", "None") else value


def load_bag(
    path: Path | str,
    *,
    topic_map: TopicMap,
    needed: Mapping[str, str],
    optional: Iterable[str] = (),
    copy: bool = False,
) -> RecordedBag:
    """Read ``path`` once: the streams of the ``needed`` NAMEs (NAME -> who needs it, for the error message) and of
    the ``optional`` NAMEs the bag has; with ``copy``, also every connection's raw messages.

    Every failure is a one-line BagError naming the bag and what is wrong.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    table = topic_table(path)
    custom = custom_data(path)
    missing = [name for name in needed if topic_map.topic(name) not in table]
    if missing:
        raise BagError(f"{path}: {_missing_message(missing, needed, topic_map, table)}")
    present = [name for name in optional if name not in needed and topic_map.topic(name) in table]
    names = [*needed, *present]
    for name in names:
        msgtype = table[topic_map.topic(name)][0]
        if msgtype != ROLES[name].msgtype:
            raise BagError(f"{path}: {topic_map.describe(name)} is {msgtype}, expected {ROLES[name].msgtype}")
    empty = [topic_map.describe(name) for name in needed if table[topic_map.topic(name)][1] == 0]
    if empty:
        raise BagError(f"{path}: no messages on {', '.join(empty)}")
    wanted = {topic_map.topic(name) for name in names}
    connections, raw = read_connections(path, None if copy else wanted)
    by_topic: dict[str, list[tuple[int, bytes]]] = {}
    for connection in connections:
        if connection.topic in wanted:
            by_topic.setdefault(connection.topic, []).extend(raw[connection.id])
    streams = {}
    for name in names:
        topic = topic_map.topic(name)
        messages = by_topic.get(topic, [])
        if len({c.id for c in connections if c.topic == topic}) > 1:
            messages.sort(key=lambda item: item[0])  # several connections on one topic: merge by log time
        streams[name] = _decode(path, name, topic_map, messages)
    return RecordedBag(path=path, custom=custom, topic_map=topic_map, streams=streams,
                       connections=connections if copy else [], raw=raw if copy else {})


def _missing_message(missing: Sequence[str], needed: Mapping[str, str], topic_map: TopicMap,
                     table: Mapping[str, tuple[str, int]]) -> str:
    parts = []
    for name in missing:
        candidates = sorted(t for t, (msgtype, _) in table.items() if msgtype == ROLES[name].msgtype)
        hint = f"; the bag has {ROLES[name].msgtype} on {', '.join(candidates)}" if candidates else ""
        parts.append(f"{topic_map.describe(name)} needed by {needed[name]}{hint}")
    names = " ".join(f"{name}=TOPIC" for name in missing)
    return f"missing topic(s): {'; '.join(parts)} (map with --topic-map {names})"


def _decode(path: Path, name: str, topic_map: TopicMap, messages: list[tuple[int, bytes]]) -> Stream:
    deserializer = FastDeserializer(ROLES[name])
    log_ns: list[int] = []
    stamps: list[int] = []
    values: list[Any] = []
    for index, (timestamp, data) in enumerate(messages):
        try:
            stamp, value = deserializer.deserialize(data)
        except (struct.error, TypeError, ValueError) as exc:
            raise BagError(f"{path}: {topic_map.describe(name)} message {index} is malformed "
                           f"({exc.__class__.__name__}: {exc})") from exc
        log_ns.append(timestamp)
        stamps.append(stamp)
        values.append(value)
    return Stream(topic=topic_map.topic(name), log_ns=log_ns, stamps=stamps, values=values)


# --- synchronisation ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SyncedStep:
    """One computed step of a node: header stamp, log time of the message that completed it, inputs in order."""

    stamp: int
    log_ns: int
    inputs: tuple[Any, ...]
    dt: float | None = None  # [s] policy latest: the measured, bounded period the node's core steps over


SYNC_POLICIES = ("exact", "latest")
LATEST_TRIGGER = "imu"  # replay's policy latest: the IMU starts a step, as in both estimator nodes (node_specs)


def synchronize(streams: Mapping[str, Stream], inputs: Sequence[str], *, policy: str = "exact",
                max_age_ns: int = 10_000_000) -> list[SyncedStep]:
    """The steps a StepNode with these inputs computes from the streams delivered in log-time order.

    Ties in log time are taken in ``inputs`` order (DDS gives no order across topics either; with exact-stamp
    synchronisation the order only matters for duplicated stamps). ``policy`` ``latest`` pairs as a node under
    ``sync.policy: latest`` does (edtsc_common.stamp_sync): each IMU message starts a step with the nearest
    sample of the other inputs within ``max_age_ns``, for bags whose sensors are stamped apart (a car's).
    """
    merged = heapq.merge(*(_tagged(streams[name], i) for i, name in enumerate(inputs)))
    trigger = LATEST_TRIGGER if policy == "latest" else None
    sync = StampSynchronizer(inputs, policy=policy, trigger=trigger, max_age=max_age_ns)
    add = sync.add
    steps: list[SyncedStep] = []
    for log, slot_index, _, stamp, value in merged:
        for step in add(inputs[slot_index], stamp, value):
            steps.append(SyncedStep(step.stamp, log, tuple(step.values[name] for name in inputs), step.dt))
    return steps


def previous_step_values_latest(steps: Sequence[SyncedStep], stream: Stream | None, *,
                                max_age_ns: int = 10_000_000) -> list[Any]:
    """Policy latest's previous-step input per step: the newest message stamped before the step and at most
    ``max_age_ns`` older (edtsc_common.stamp_sync), else None."""
    if stream is None:
        return [None] * len(steps)
    stamps = sorted(zip(stream.stamps, range(len(stream.stamps)), strict=False))
    out: list[Any] = []
    j = -1
    for step in steps:
        while j + 1 < len(stamps) and stamps[j + 1][0] < step.stamp:
            j += 1
        fresh = j >= 0 and step.stamp - stamps[j][0] <= max_age_ns
        out.append(stream.values[stamps[j][1]] if fresh else None)
    return out


def previous_step_values(steps: Sequence[SyncedStep], stream: Stream | None) -> list[Any]:
    """Per step, the previous-step input a StepNode hands its core (edtsc_common.stamp_sync): None on the first
    step; else the message stamped as the step computed before it; if that one is missing but a later one exists
    (skipped upstream), the newest earlier one held since the step before (None if there is none). Where the node
    would still be waiting (nothing at or after that stamp: the bag ends), None.

    The synchroniser gets each message before the first step stamped at or after it (in lockstep a node's output
    of step k is out before the plant publishes step k+1), the first copy of a duplicated stamp only.
    ``stream``: the input's messages (recorded, or a replay's own estimates), or None (no such input: None on
    every step)."""
    if stream is None:
        return [None] * len(steps)
    first: dict[int, Any] = {}
    for stamp, value in zip(stream.stamps, stream.values, strict=True):
        first.setdefault(stamp, value)
    messages = sorted(first.items(), key=lambda item: item[0])
    sync = StampSynchronizer(("step",), ("previous",))
    out: list[Any] = [None] * len(steps)  # None stays where the node would still wait
    j = 0
    for i, step in enumerate(steps):
        emitted = []
        while j < len(messages) and messages[j][0] <= step.stamp:
            emitted += sync.add("previous", *messages[j])
            j += 1
        emitted += sync.add("step", step.stamp, i)
        for done in emitted:
            out[done.values["step"]] = done.values["previous"]
    return out


def _tagged(stream: Stream, index: int):
    """(log time, input index, sequence, stamp, value): the sequence keeps equal log times of one input in order
    and stops heapq from ever comparing two values."""
    for sequence, (log, stamp, value) in enumerate(zip(stream.log_ns, stream.stamps, stream.values, strict=True)):
        yield log, index, sequence, stamp, value


class _Empty:
    __slots__ = ()

    def __repr__(self) -> str:
        return "<no message>"


_EMPTY = _Empty()

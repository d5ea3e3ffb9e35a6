"""The ROS engine's fault stage on the wire: which topics a fault relay takes over, and the lockstep notices of
messages that will never come (pure, no rclpy; the relay node is ``edtsc_bringup.fault_relay_node``).

For each faulted topic the publisher's output is remapped to ``<topic>/raw``; the relay reads it, applies the same
:class:`~edtsc_common.faults.FaultStage` as the in-process engine and publishes what the stage delivers on the
contract topic. ``node.kill@T:NAME`` remaps the killed node's outputs the same way: the relay forwards them up to
step round(T / dt) and none after, so what the graph sees does not depend on when the SIGKILL lands.

Why notices. In lockstep, time is the stamps: a receiver cannot tell a withheld message from one still on its way
by waiting (wall time would make the run depend on the host's load). The relay is the one place that knows, so
for every message it withholds at step k it publishes a notice on :data:`NOTICE_TOPIC`: stamp k and every topic
that will not be published at step k because of it (:func:`unpublished_closure`: a core node computes a step only
when all its same-step inputs arrived; the node that publishes every period, the integrator, always publishes).
A node's synchroniser then resolves the step without that input (edtsc_common.stamp_sync ``withhold``): the
integrator steps with None for it (its fallback chain decides), the others skip the step, and a previous-step input
noticed for step k-1 is None at step k, which is exactly the in-process engine's rule (api/faulted.py). A
real car's receivers would use a deadline instead; the realtime graph's nodes do (their watchdogs and timers).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from edtsc_common.faults import FaultSpec, FaultStage
from edtsc_common.node_specs import NodeSpec, by_name, core_nodes

__all__ = ["KILL_TOPIC", "NOTICE_TOPIC", "RAW_SUFFIX", "RelayPlan", "decode_notice", "encode_notice", "kill_of",
           "raw_topic", "relay_plan", "unpublished_closure"]

NOTICE_TOPIC = "/sim/fault/withheld"  # std_msgs/String "STAMP_NS TOPIC [TOPIC ...]" (encode_notice)
KILL_TOPIC = "/sim/fault/kill"  # std_msgs/UInt64, latched: the relay asks the launcher to SIGKILL now (data: k_T)
RAW_SUFFIX = "/raw"


def raw_topic(name: str) -> str:
    """Where a faulted topic's publisher writes instead (``/imu/data`` -> ``/imu/data/raw``)."""
    return name + RAW_SUFFIX


def unpublished_closure(withheld: Iterable[str], specs: Sequence[NodeSpec] | None = None) -> frozenset[str]:
    """Every topic not published at a step where the topics ``withheld`` are not delivered: those, and the outputs
    of every core node with a same-step input among them, transitively, except the nodes that publish every
    period (``every_period``: the integrator). Previous-step inputs do not propagate (a missing one is None)."""
    specs = core_nodes() if specs is None else specs
    closed = set(withheld)
    grown = True
    while grown:
        grown = False
        for spec in specs:
            if spec.every_period or not any(topic.name in closed for _, topic in spec.inputs):
                continue
            new = set(spec.publishes) - closed
            if new:
                closed |= new
                grown = True
    return frozenset(closed)


def encode_notice(stamp: int, names: Iterable[str]) -> str:
    return " ".join((str(int(stamp)), *sorted(names)))


def decode_notice(text: str) -> tuple[int, frozenset[str]]:
    """(stamp [ns], topic names) of a notice; ValueError for a malformed one."""
    head, *names = text.split()
    return int(head), frozenset(names)


@dataclass(frozen=True)
class RelayPlan:
    """What the relay takes over in one run.

    plant_topics: the plant's topics the stage faults (the plant publishes them on ``raw_topic``);
    killed: the node killed by ``node.kill`` (None: none); kill_step: the first step it does not publish;
    killed_outputs: its output topics (it publishes them on ``raw_topic``)."""

    plant_topics: tuple[str, ...]
    killed: str | None = None
    kill_step: int = 0
    killed_outputs: tuple[str, ...] = ()

    @property
    def active(self) -> bool:
        return bool(self.plant_topics or self.killed)

    def withholds(self, topic: str) -> bool:
        """True if a notice may name ``topic``: a faulted plant topic or the killed node's output, or a topic
        downstream of one (:func:`unpublished_closure`). The plant listens to notices only when its command topic
        is one (``node.kill@T:integrator``: its command timeout, edtsc_plant.command_timeout)."""
        return topic in unpublished_closure((*self.plant_topics, *self.killed_outputs))

    def whole_topics(self) -> tuple[str, ...]:
        """The topics a lockstep run with this plan publishes on every step: the plant's, and every core node's
        output no notice can name (with the integrator killed: every estimate and control; otherwise the
        integrator's, which publishes every period). The recorder's progress and completeness topics."""
        gappy = unpublished_closure((*self.plant_topics, *self.killed_outputs))
        plant = by_name("plant").publishes
        return (*plant, *(name for spec in core_nodes() for name in spec.publishes if name not in gappy))

    def remaps(self, node: str) -> tuple[str, ...]:
        """The topics node ``node`` (a NodeSpec name, or ``recorder``) publishes or reads on ``raw_topic``: the
        plant its faulted outputs, the killed node its outputs, the recorder the plant's faulted topics (the bag
        holds what the plant published, as in process)."""
        if node in ("plant", "recorder"):
            return self.plant_topics
        return self.killed_outputs if node == self.killed else ()


def kill_of(faults: Sequence[FaultSpec], dt: float) -> tuple[str | None, int]:
    """(the node ``node.kill`` kills, the first step it does not publish: round(T / dt)); (None, 0) without one;
    ValueError for a second one. Both engines' rule (the relay's plan; api/faulted.py in process)."""
    kills = [f for f in faults if f.kind == "node.kill"]
    if len(kills) > 1:
        raise ValueError("node.kill: one per run")
    return (kills[0].node, round(kills[0].start / dt)) if kills else (None, 0)


def relay_plan(faults: Sequence[FaultSpec], dt: float) -> RelayPlan:
    """The relay's plan for ``faults`` (wire faults and at most one ``node.kill``; ``foreign.command`` is not a
    relay's: ValueError)."""
    killed, kill_step = kill_of(faults, dt)
    if any(f.kind == "foreign.command" for f in faults):
        raise ValueError("foreign.command: not a fault of the relay")
    plant_topics = FaultStage(faults, seed=0, dt=dt).topics()
    if killed is None:
        return RelayPlan(plant_topics=tuple(plant_topics))
    return RelayPlan(plant_topics=tuple(plant_topics), killed=killed, kill_step=kill_step,
                     killed_outputs=by_name(killed).publishes)

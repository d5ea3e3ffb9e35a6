"""The in-process closed loop with faults injected on the wire (``edtsc sim --fault SPEC``, issue 15).

The plant's chain topics (IMU, wheels, motor feedback, driver) pass through :class:`edtsc_common.faults.FaultStage`
on their way to the cores, never inside a core: the bag records what the plant published, the cores get what the
stage delivers. Each core behaves as its node does:

- an estimator or controller computes a step only when every same-step input arrived for it (a delayed message
  counts as arriving, with its old value, as under ``sync.policy latest``); otherwise it publishes nothing that
  step and its subscribers miss it in turn. A previous-step input that was not published is None, so the torque
  observer falls back to its no-lateral-input reference (``torque_observer.lateral_input: false``) instead of
  waiting for it;
- the integrator (:data:`TOLERANT`) steps on every control period with whatever arrived (None for a missing
  input, held by its watchdog until stale) and its fallback chain decides the command (edtsc_control.fallback).

A ``foreign.command`` fault adds a second publisher on /motors/voltage_command: while it is active its command
(:func:`edtsc_common.faults.foreign_command`, no run token) is published each step under :data:`FOREIGN_COMMAND`,
stamped as the step and arriving at the plant before the integrator's (the worst case in lockstep). The plant's
token check (``loop.command_check``, as plant_node's) rejects and counts it; the plant applies the first command
it accepts, the integrator's, and reports ``plant/command_integrity`` as plant_node does
(:meth:`~edtsc_common.command_token.CommandTokenCheck.report_due`).

``node.kill@T:NAME``: the node's core is not called from step round(T / dt) on (it publishes and reports nothing
more; its outputs count as lost, as the ROS relay counts them), which is what the ROS engine's relay makes of the
SIGKILL. With the integrator killed no command comes: the plant's inverters' command timeout
(edtsc_plant.command_timeout, ``loop.command_timeout``) runs the step on zero torque (V = K_b omega_m), counts it
and reports ``plant/command_timeout``, as plant_node does on the relay's notice.

Each core node's inputs are watched by an :class:`~edtsc_common.watchdog.InputWatchdog` on the step's stamp
(``fallback.input_timeout``); a node's /diagnostics status (:func:`edtsc_common.health.input_health`) is recorded
at each step where it changes. Without faults the engine does not come here (its bags stay as they were).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from typing import Any

from edtsc_bringup.api.cores import ClosedLoop
from edtsc_bringup.api.engine import CHAIN, PLANT_CHAIN_OUTPUTS, _chain, unaccepted_command
from edtsc_common import topics
from edtsc_common.faults import FaultStage, foreign_command, foreign_command_active
from edtsc_common.health import input_health
from edtsc_common.run import CONTROL_PERIOD, step_stamp_ns
from edtsc_common.signals import MotorVoltage
from edtsc_common.watchdog import InputWatchdog
from edtsc_plant.command_timeout import STATUS_NAME as TIMEOUT_STATUS
from edtsc_plant.command_timeout import lost_step_timing, safe_command

__all__ = ["APPLIED_COMMAND", "FOREIGN_COMMAND", "INTEGRITY_STATUS", "TIMEOUT_STATUS", "TOLERANT", "Status",
           "faulted_loop_steps"]

TOLERANT = "integrator"  # the node that publishes every period whatever arrives (issue 15)
Status = tuple[str, int, str, dict[str, str]]  # (node, level, message, key values)
# the key of ``published`` under which the foreign publisher's command of the step is (its topic: VOLTAGE)
FOREIGN_COMMAND = "foreign publisher: /motors/voltage_command"
INTEGRITY_STATUS = "plant/command_integrity"  # the plant's status name for rejected commands (plant_node)
APPLIED_COMMAND = "plant: applied command"  # the key of ``published`` under which the plant's applied command is


def _finite(value: Any) -> bool:
    return all(math.isfinite(v) for v in dataclasses.astuple(value) if isinstance(v, float))


class _Watch:
    """One core node's input watchdog and its last reported status."""

    def __init__(self, spec, timeout_ns: int) -> None:
        self.names = tuple(name for name, _ in spec.inputs)
        self.watchdog = InputWatchdog(dict.fromkeys(self.names, timeout_ns), start_ns=0)
        self.non_finite: set[str] = set()
        self.reported: tuple[int, str] | None = None

    def sample(self, args, now: int) -> None:
        for name, value in zip(self.names, args, strict=True):
            if value is not None:
                finite = _finite(value)
                self.watchdog.sample(name, now, finite=finite)
                (self.non_finite.discard if finite else self.non_finite.add)(name)

    def unusable(self, now: int) -> tuple[str, ...]:
        stale = set(self.watchdog.stale(now)) | self.non_finite
        return tuple(name for name in self.names if name in stale)


def faulted_loop_steps(loop: ClosedLoop, values, stage: FaultStage, *, max_steps: int | None = None,
                       kill: tuple[str | None, int] = (None, 0),
                       ) -> Iterator[tuple[int, dict[str, Any], list[Status], tuple[str, ...]]]:
    """As :func:`edtsc_bringup.api.engine.closed_loop_steps`, with ``stage``'s faults on the wire (its ``lost``
    counts what it withheld) and ``kill`` = (node, first step it does not publish) of a ``node.kill``
    (edtsc_common.fault_wire.kill_of; (None, 0): none).

    Yields ``(k, published, statuses, withheld)``: ``published`` maps each topic published at step k to its value
    (a core that did not compute is absent; :data:`APPLIED_COMMAND`: what the plant applies), ``statuses`` the node
    statuses that changed at step k, ``withheld`` the plant topics the stage did not deliver at step k.
    """
    plant = loop.plant
    if plant.ideal_yaw_moment:
        raise ValueError("plant.ideal_yaw_moment: no fault injection with the design study's ideal actuator")
    chain = _chain(loop, values)
    timeout_ns = loop.integrator.fallback_params.input_timeout_ns
    watches = {spec.name: _Watch(spec, timeout_ns) for spec in CHAIN if spec.name != TOLERANT}
    reported = [None]  # the integrator's last reported (level, message)
    plant_topics = tuple(t.name for t in PLANT_CHAIN_OUTPUTS)
    foreign = (MotorVoltage(*foreign_command(plant.params.motor.supply_voltage)) if stage.foreign else None)
    previous: dict[str, Any] = {}  # what was delivered last step: the previous-step inputs' source
    while not plant.finished and (max_steps is None or plant.step_index < max_steps):
        k = plant.step_index
        imu, wheels, feedback = plant.sensors()
        published: dict[str, Any] = dict(zip(plant_topics, (imu, wheels, feedback, plant.driver_input()),
                                             strict=True))
        wire: dict[str, Any] = {}
        for name in plant_topics:
            delivery = stage.deliver(name, k, published[name])
            if delivery is not None:
                wire[name] = delivery.value
        dead = kill[0] if kill[0] is not None and k >= kill[1] else None
        statuses = _chain_step(loop, chain, watches, stage, wire, published, previous, k, dead)
        if dead != TOLERANT:
            _integrator_status(loop, reported, statuses)
        published[topics.GROUND_TRUTH.name] = plant.ground_truth()
        if foreign is not None and foreign_command_active(stage.foreign, k, CONTROL_PERIOD):
            published[FOREIGN_COMMAND] = foreign
        command = _plant_command(loop, values, published, k)
        statuses += _plant_statuses(loop, k)
        yield k, published, statuses, tuple(name for name in plant_topics if name not in wire)
        plant.step(command)
        previous = wire


def _chain_step(loop: ClosedLoop, chain, watches, stage: FaultStage, wire: dict[str, Any],
                published: dict[str, Any], previous: dict[str, Any], k: int, dead: str | None) -> list[Status]:
    """One step of the cores in CHAIN order: each watches its inputs, computes on complete ones (the integrator on
    whatever arrived) and adds its outputs to ``wire`` and ``published``; the node ``dead`` (killed) computes and
    reports nothing, its outputs counted as lost in ``stage`` (as the ROS relay counts them). Returns the statuses
    that changed."""
    now = step_stamp_ns(k)
    statuses: list[Status] = []
    for spec, (step, inputs, previous_inputs, outputs) in zip(CHAIN, chain, strict=True):
        if spec.name == dead:
            for name in spec.publishes:
                stage.lost[name] = stage.lost.get(name, 0) + 1
            continue
        args = [wire.get(name) for name in inputs]
        watch = watches.get(spec.name)
        if watch is not None:
            watch.sample(args, now)
            status = input_health(watch.unusable(now))
            if status[:2] != watch.reported:
                watch.reported = status[:2]
                statuses.append((spec.name, *status))
            if any(a is None for a in args):
                continue  # exact synchronisation: the step is incomplete, nothing published
        result = step(*args, *[previous.get(name) for name in previous_inputs])
        produced = dict(zip(outputs, (result,) if len(outputs) == 1 else result, strict=True))
        wire.update(produced)
        published.update(produced)
    return statuses


def _integrator_status(loop: ClosedLoop, reported: list, statuses: list[Status]) -> None:
    """The integrator's fallback status, appended to ``statuses`` when it changed (``reported[0]``: the last)."""
    chain_fallback = loop.integrator.fallback
    status = input_health(chain_fallback.causes, int(chain_fallback.level), chain_fallback.level.name)
    if status[:2] != reported[0]:
        reported[0] = status[:2]
        statuses.append((TOLERANT, *status))


def _plant_statuses(loop: ClosedLoop, k: int) -> list[Status]:
    """The plant's command statuses due at step ``k`` (as plant_node reports them)."""
    out: list[Status] = []
    if loop.command_check.report_due(k):
        out.append((INTEGRITY_STATUS, *loop.command_check.status()))
    if loop.command_timeout.report_due(k):
        out.append((TIMEOUT_STATUS, *loop.command_timeout.status()))
    return out


def _plant_command(loop: ClosedLoop, values, published: dict[str, Any], k: int):
    """The command the plant applies at step ``k``: the first arriving one (the foreign publisher's, then the
    integrator's) its token check accepts, the others rejected and counted there; with no integrator command at
    all (it was killed) the inverters' safe command, zero torque, counted as lost (edtsc_plant.command_timeout),
    with the lost step's /sim/step_timing. Also stored under :data:`APPLIED_COMMAND` in ``published``."""
    own = published.get(topics.command_topic(values).name)
    applied = None
    for command in (published.get(FOREIGN_COMMAND), own):
        if command is not None and loop.command_check.accept(command) and applied is None:
            applied = command
    if applied is None and own is not None:
        raise RuntimeError(unaccepted_command(loop.command_check, own))
    if applied is None:
        loop.command_timeout.lose(k)
        applied = safe_command(loop.plant, topics.command_interface(values))
        published[topics.STEP_TIMING.name] = lost_step_timing(k)
    else:
        loop.command_timeout.applied(k)
    published[APPLIED_COMMAND] = applied
    return applied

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

__all__ = ["FOREIGN_COMMAND", "INTEGRITY_STATUS", "TOLERANT", "Status", "faulted_loop_steps"]

TOLERANT = "integrator"  # the node that publishes every period whatever arrives (issue 15)
Status = tuple[str, int, str, dict[str, str]]  # (node, level, message, key values)
# the key of ``published`` under which the foreign publisher's command of the step is (its topic: VOLTAGE)
FOREIGN_COMMAND = "foreign publisher: /motors/voltage_command"
INTEGRITY_STATUS = "plant/command_integrity"  # the plant's status name for rejected commands (plant_node)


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
                       ) -> Iterator[tuple[int, dict[str, Any], list[Status], tuple[str, ...]]]:
    """As :func:`edtsc_bringup.api.engine.closed_loop_steps`, with ``stage``'s faults on the wire (its ``lost``
    counts what it withheld).

    Yields ``(k, published, statuses, withheld)``: ``published`` maps each topic published at step k to its value
    (a core that did not compute is absent), ``statuses`` the node statuses that changed at step k, ``withheld``
    the plant topics the stage did not deliver at step k.
    """
    plant = loop.plant
    if plant.ideal_yaw_moment:
        raise ValueError("plant.ideal_yaw_moment: no fault injection with the design study's ideal actuator")
    chain = _chain(loop, values)
    timeout_ns = loop.integrator.fallback_params.input_timeout_ns
    watches = {spec.name: _Watch(spec, timeout_ns) for spec in CHAIN if spec.name != TOLERANT}
    integrator_reported: tuple[int, str] | None = None
    plant_topics = tuple(t.name for t in PLANT_CHAIN_OUTPUTS)
    voltage_ = topics.command_topic(values).name  # the plant's set-points: volts, or currents (command.interface)
    foreign = (MotorVoltage(*foreign_command(plant.params.motor.supply_voltage)) if stage.foreign else None)
    previous: dict[str, Any] = {}  # what was delivered last step: the previous-step inputs' source
    while not plant.finished and (max_steps is None or plant.step_index < max_steps):
        k = plant.step_index
        now = step_stamp_ns(k)
        imu, wheels, feedback = plant.sensors()
        published: dict[str, Any] = dict(zip(plant_topics, (imu, wheels, feedback, plant.driver_input()),
                                             strict=True))
        wire: dict[str, Any] = {}
        for name in plant_topics:
            delivery = stage.deliver(name, k, published[name])
            if delivery is not None:
                wire[name] = delivery.value
        statuses: list[Status] = []
        for spec, (step, inputs, previous_inputs, outputs) in zip(CHAIN, chain, strict=True):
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
        chain_fallback = loop.integrator.fallback
        status = input_health(chain_fallback.causes, int(chain_fallback.level), chain_fallback.level.name)
        if status[:2] != integrator_reported:
            integrator_reported = status[:2]
            statuses.append((TOLERANT, *status))
        published[topics.GROUND_TRUTH.name] = plant.ground_truth()
        if foreign is not None and foreign_command_active(stage.foreign, k, CONTROL_PERIOD):
            published[FOREIGN_COMMAND] = foreign
        command = _plant_command(loop, [published.get(FOREIGN_COMMAND), published[voltage_]])
        if loop.command_check.report_due(k):
            statuses.append((INTEGRITY_STATUS, *loop.command_check.status()))
        yield k, published, statuses, tuple(name for name in plant_topics if name not in wire)
        plant.step(command)
        previous = wire


def _plant_command(loop: ClosedLoop, arriving: list) -> MotorVoltage:
    """The command the plant applies: the first of ``arriving`` (in order, None: nothing) its token check
    accepts; the others are rejected and counted there."""
    applied = None
    for command in arriving:
        if command is not None and loop.command_check.accept(command) and applied is None:
            applied = command
    if applied is None:
        raise RuntimeError(unaccepted_command(loop.command_check, arriving[-1]))
    return applied

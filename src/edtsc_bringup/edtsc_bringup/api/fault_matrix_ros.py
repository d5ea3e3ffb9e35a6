"""The fault matrix's ROS rows (issue 15): a case run on the ROS engine (seven processes in lockstep, the fault
relay of edtsc_bringup.fault_relay_node) and its :class:`~edtsc_bringup.api.fault_matrix.FaultRun` read back
from the bag.

The fallback level is not a message field: it is the integrator core's state. :func:`bag_case` recovers it by
replaying the integrator's inputs as the graph delivered them (the plant's recorded chain topics through the same
seeded :class:`~edtsc_common.faults.FaultStage` the relay ran, the estimates and controls as recorded, None where
a step is missing) through a fresh integrator core, and checks that the replay's every command equals the
recorded one bit for bit (a ValueError at the first step that differs): the levels are then the recorded run's.
``foreign.command``: the launcher's foreign publisher, not the relay; the integrator's commands are those with the
run's token, and the row's ``rejected_commands`` is the plant's final ``plant/command_integrity`` count.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from edtsc_bringup.api.cores import build_closed_loop
from edtsc_bringup.api.fault_matrix import START, FaultRun
from edtsc_bringup.api.sim import execute, run_config
from edtsc_bringup.bagio.reader import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.cdr import FastDeserializer
from edtsc_common.command_token import run_token
from edtsc_common.fault_wire import relay_plan
from edtsc_common.faults import FaultStage, parse_fault
from edtsc_common.node_specs import by_name
from edtsc_common.run import CONTROL_PERIOD, STEP_NS

__all__ = ["ROS_CASES", "bag_case", "ros_fault_cases", "run_ros_case"]

# the ROS rows (issue 15: at least these on dlc100 fis); (spec template, expected fallback level or None)
ROS_CASES: tuple[tuple[str, int | None], ...] = (
    ("imu.dropout@{T}:0.5", 1),
    ("wheels.stuck@{T}:0.5", None),
    # the yaw controller needs the lateral estimate: no yaw input from T on, the differential action alone; the
    # torque observer goes on with its no-lateral-input reference
    ("node.kill@{T}:lateral_estimator", 1),
    # a second, token-less publisher (the launcher's foreign_publisher process): rejected by the plant, no fallback
    ("foreign.command@{T}:0.5", None),
)
PLANT_CHAIN = (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER)
CHAIN_TOPICS = (topics.TRACTION, topics.LATERAL, topics.YAW, topics.SLIP)


def ros_fault_cases(scenario: str) -> tuple[tuple[str, int | None], ...]:
    return tuple((template.format(T=START[scenario]), level) for template, level in ROS_CASES)


def run_ros_case(scenario: str, spec: str | None, out: Path, *, mode: str = "fis", seed: int = 1,
                 duration: float | None = None) -> FaultRun:
    """The ROS graph's lockstep run of ``scenario`` with fault ``spec`` (None: none), recorded to ``out``."""
    config = run_config(scenario=scenario, mode=mode, clock="lockstep", seed=seed, duration=duration)
    faults = (parse_fault(spec),) if spec else ()
    execute(config, engine="ros", out=out, quiet=True, faults=faults)
    return bag_case(out, scenario, spec, config.values_dict())


def _by_step(messages, topic, token: int | None = None) -> dict[int, object]:
    """Step -> message of ``topic``; ``token``: only the commands carrying it (the integrator's, not a foreign one)."""
    deserialize = FastDeserializer(topic).deserialize
    out = {}
    for _, raw in messages.get(topic.name, ()):
        stamp, value = deserialize(bytes(raw))
        if token is None or value.run_token == token:
            out[stamp // STEP_NS] = value
    return out


def _rejected_commands(statuses) -> int:
    """The plant's last ``plant/command_integrity`` count (0 without one); ``statuses``: DiagnosticStatus."""
    counts = [int({v.key: v.value for v in s.values}["rejected_commands"]) for s in statuses
              if s.name == "plant/command_integrity"]
    return counts[-1] if counts else 0


def bag_case(bag: Path, scenario: str, spec: str | None, values) -> FaultRun:
    """The matrix record of a ROS bag (module docstring)."""
    messages = read_messages(bag, raw=True)
    steps = int(custom_data(bag)["edtsc.steps"])
    recorded = {t.name: _by_step(messages, t) for t in (*PLANT_CHAIN, *CHAIN_TOPICS, topics.GROUND_TRUTH)}
    recorded[topics.VOLTAGE.name] = _by_step(messages, topics.VOLTAGE, token=run_token(values))
    faults = (parse_fault(spec),) if spec else ()
    wire = tuple(f for f in faults if f.kind != "foreign.command")  # the relay's (foreign: the launcher's process)
    seed = int(values["run.seed"])
    stage = FaultStage(faults, seed=seed, dt=CONTROL_PERIOD)
    plan = relay_plan(wire, CONTROL_PERIOD)
    integrator = build_closed_loop(values).integrator
    names = [name for name, _ in by_name("integrator").inputs]
    fault_topic = wire[0].topic if wire else ""
    commands, levels, caused, withheld = [], [], [], []
    for k in range(steps):
        delivered = {}
        for topic in PLANT_CHAIN:
            delivery = stage.deliver(topic.name, k, recorded[topic.name][k])
            delivered[topic.name] = None if delivery is None else delivery.value
        delivered.update({t.name: recorded[t.name].get(k) for t in CHAIN_TOPICS})
        lost = delivered.get(fault_topic) is None if fault_topic else k >= plan.kill_step and bool(plan.killed)
        args = [delivered[topic.name] for _, topic in by_name("integrator").inputs]
        command, _fis = integrator.step(*args)
        if (command.left, command.right) != (recorded[topics.VOLTAGE.name][k].left,
                                             recorded[topics.VOLTAGE.name][k].right):
            raise ValueError(f"{bag}: the integrator's replay differs from the recorded command at step {k} "
                             f"(inputs {dict(zip(names, args, strict=True))})")
        commands.append((command.left, command.right))
        levels.append(int(integrator.fallback.level))
        caused.append(bool(integrator.fallback.causes))
        withheld.append(lost)
    truth = recorded[topics.GROUND_TRUTH.name]
    diagnostics = [(stamp, status) for stamp, array in
                   read_messages(bag, [topics.DIAGNOSTICS.name])[topics.DIAGNOSTICS.name] for status in array.status]
    statuses = [(stamp // STEP_NS, status.name, int.from_bytes(status.level, "little")
                 if isinstance(status.level, bytes) else int(status.level), status.message)
                for stamp, status in diagnostics]
    lost_counts = json.loads(custom_data(bag).get("edtsc.fault_lost", "{}"))
    params = integrator.fallback_params
    return FaultRun(scenario=scenario, spec=spec or "none", commands=np.array(commands), levels=np.array(levels),
                    body_slip=np.array([truth[k].body_slip_angle for k in range(steps)]),
                    path_error=np.array([truth[k].path_lateral_error for k in range(steps)]),
                    caused=np.array(caused), withheld=np.array(withheld), statuses=statuses, lost=lost_counts,
                    unpublished={t.name: steps - len(recorded[t.name]) for t in CHAIN_TOPICS
                                 if len(recorded[t.name]) < steps},
                    recovery_time=params.recovery_time, recovery_rate=params.recovery_rate,
                    rejected_commands=_rejected_commands(status for _, status in diagnostics))

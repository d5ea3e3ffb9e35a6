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
``published``: the bag's ``edtsc.published``, every publisher's own counts (edtsc_common.published_counts; not
/diagnostics), against ``recorded``, the MCAP's records counted with the mcap library.
``node.kill@T:integrator``: from the kill step on the plant applied its zero-torque command (K_b omega_m), which
is recomputed from the ground truth; ``timed_out`` is the plant's /sim/step_timing ``deadline_missed`` (in lockstep
set only for a lost command) and ``lost_commands`` its final ``plant/command_timeout`` count.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from edtsc_bringup.api.cores import build_closed_loop
from edtsc_bringup.api.fault_matrix import CASES, START, FaultRun, recorded_counts
from edtsc_bringup.api.sim import execute, run_config
from edtsc_bringup.bagio.reader import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.cdr import FastDeserializer
from edtsc_common.command_token import run_token
from edtsc_common.fault_wire import relay_plan
from edtsc_common.faults import FaultStage, parse_fault
from edtsc_common.node_specs import by_name
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_common.signals import MotorVoltage
from edtsc_plant.command_timeout import STATUS_NAME as TIMEOUT_STATUS
from edtsc_plant.params import load_plant_params

__all__ = ["ROS_CASES", "bag_case", "ros_fault_cases", "run_ros_case"]

# the ROS rows (issue 15: every fault of the in-process matrix, on dlc100 and track, plus the node kills);
# (spec template, expected fallback level or None)
ROS_CASES: tuple[tuple[str, int | None], ...] = (
    *CASES,
    # the yaw controller needs the lateral estimate: no yaw input from T on, the differential action alone; the
    # torque observer goes on with its no-lateral-input reference
    ("node.kill@{T}:lateral_estimator", 1),
    # the integrator killed: no command from T on; the plant's inverters go to zero torque at once (their command
    # timeout, edtsc_plant.command_timeout), and no fallback level of the (dead) integrator applies
    ("node.kill@{T}:integrator", None),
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


def bag_case(bag: Path, scenario: str, spec: str | None, values) -> FaultRun:
    """The matrix record of a ROS bag (module docstring)."""
    messages = read_messages(bag, raw=True)
    steps = int(custom_data(bag)["edtsc.steps"])
    recorded = {t.name: _by_step(messages, t) for t in (*PLANT_CHAIN, *CHAIN_TOPICS, topics.GROUND_TRUTH,
                                                         topics.STEP_TIMING)}
    recorded[topics.VOLTAGE.name] = _by_step(messages, topics.VOLTAGE, token=run_token(values))
    faults = (parse_fault(spec),) if spec else ()
    replay = _replay(bag, recorded, faults, values, steps)
    truth = recorded[topics.GROUND_TRUTH.name]
    diagnostics = [(stamp, status) for stamp, array in
                   read_messages(bag, [topics.DIAGNOSTICS.name])[topics.DIAGNOSTICS.name] for status in array.status]
    statuses = [(stamp // STEP_NS, status.name, int.from_bytes(status.level, "little")
                 if isinstance(status.level, bytes) else int(status.level), status.message)
                for stamp, status in diagnostics]
    lost_counts = json.loads(custom_data(bag).get("edtsc.fault_lost", "{}"))
    # the publishers' own counts (edtsc_common.published_counts: /diagnostics is not counted) and the MCAP's records
    published = json.loads(custom_data(bag).get("edtsc.published", "{}"))
    recorded_ = {t: n for t, n in recorded_counts(bag).items() if t != topics.DIAGNOSTICS.name}
    params = build_closed_loop(values).integrator.fallback_params
    return FaultRun(scenario=scenario, spec=spec or "none", commands=np.array(replay["commands"]),
                    levels=np.array(replay["levels"]),
                    body_slip=np.array([truth[k].body_slip_angle for k in range(steps)]),
                    path_error=np.array([truth[k].path_lateral_error for k in range(steps)]),
                    caused=np.array(replay["caused"]), withheld=np.array(replay["withheld"]), statuses=statuses,
                    lost=lost_counts, unpublished={t.name: steps - len(recorded[t.name]) for t in CHAIN_TOPICS
                                                   if len(recorded[t.name]) < steps},
                    recovery_time=params.recovery_time, recovery_rate=params.recovery_rate,
                    rejected_commands=_last_count(diagnostics, "plant/command_integrity", "rejected_commands"),
                    timed_out=np.array([recorded[topics.STEP_TIMING.name][k].deadline_missed for k in range(steps)]),
                    lost_commands=_last_count(diagnostics, TIMEOUT_STATUS, "lost_commands"), published=published,
                    recorded=recorded_ if published else {}, bag=bag)


def _replay(bag: Path, recorded, faults, values, steps: int) -> dict[str, list]:
    """The integrator core replayed on its inputs as the relay delivered them, step by step (module docstring):
    per step the command [V] the plant applied, the fallback level, whether it had a cause, whether the fault's
    topic was withheld. With the integrator killed, from the kill step on the command is the plant's zero-torque
    one recomputed from the ground truth (:func:`_zero_torque`) and the level the one the integrator died with."""
    wire = tuple(f for f in faults if f.kind != "foreign.command")  # the relay's (foreign: the launcher's process)
    stage = FaultStage(faults, seed=int(values["run.seed"]), dt=CONTROL_PERIOD)
    plan = relay_plan(wire, CONTROL_PERIOD)
    integrator = build_closed_loop(values).integrator
    names = [name for name, _ in by_name("integrator").inputs]
    fault_topic = wire[0].topic if wire else ""
    out: dict[str, list] = {"commands": [], "levels": [], "caused": [], "withheld": []}
    for k in range(steps):
        delivered = {}
        for topic in PLANT_CHAIN:
            delivery = stage.deliver(topic.name, k, recorded[topic.name][k])
            delivered[topic.name] = None if delivery is None else delivery.value
        delivered.update({t.name: recorded[t.name].get(k) for t in CHAIN_TOPICS})
        dead = bool(plan.killed) and k >= plan.kill_step
        if plan.killed == "integrator" and dead:
            command = _zero_torque(recorded[topics.GROUND_TRUTH.name][k], values)
        else:
            args = [delivered[topic.name] for _, topic in by_name("integrator").inputs]
            command, _fis = integrator.step(*args)
            if (command.left, command.right) != (recorded[topics.VOLTAGE.name][k].left,
                                                 recorded[topics.VOLTAGE.name][k].right):
                raise ValueError(f"{bag}: the integrator's replay differs from the recorded command at step {k} "
                                 f"(inputs {dict(zip(names, args, strict=True))})")
        out["commands"].append((command.left, command.right))
        out["levels"].append(int(integrator.fallback.level))
        out["caused"].append(bool(integrator.fallback.causes))
        out["withheld"].append(delivered.get(fault_topic) is None if fault_topic else dead)
    return out


def _zero_torque(truth, values) -> MotorVoltage:
    """The plant's zero-torque command at the state of ``truth`` (a GroundTruth): K_b omega_m per rear motor with
    omega_m = omega_wheel / G, the same operations as PlantSimulator.zero_torque_command on the same state (the
    ground truth of step k is that state), so a lost step's command is recovered bit for bit."""
    motor = load_plant_params(values).motor
    k_b, gear = motor.back_emf_mechanical, motor.gear_ratio
    return MotorVoltage(left=k_b * float(truth.wheel_speed[2]) / gear, right=k_b * float(truth.wheel_speed[3]) / gear)


def _last_count(diagnostics, name: str, key: str) -> int:
    """The last value of ``key`` in the statuses called ``name`` (0 without one); ``diagnostics``: (stamp,
    DiagnosticStatus) pairs."""
    counts = [int({v.key: v.value for v in s.values}[key]) for _, s in diagnostics if s.name == name]
    return counts[-1] if counts else 0

"""The fault matrix's ROS rows (issue 15), long: every fault of the in-process matrix plus the two node kills, on
dlc100 and track in mode fis, on the seven-process lockstep graph with its fault relay. The same properties as the
in-process rows (tests/faults/test_fault_matrix.py): no non-finite command, every command within the supply, the
fallback level within 2 control periods of its cause and the recovery rule, no spin (|beta| < 10 deg), a bounded
path error, every published message in the bag (each process's own count against the MCAP's records), and
/diagnostics naming the stale input and the level. Every row also equals the in-process engine's run of the same
fault command for command, level for level and in the car's path and slip. ``node.kill``: the launcher SIGKILLs
the node and reports it, and the rest go to their fallbacks: with the lateral estimator, the torque observer's
no-lateral-input reference (checked by replaying its core) and the integrator's level 1, held to the end (the node
does not come back); with the integrator, the plant's inverters' command timeout: zero torque (V = K_b omega_m)
from the kill step on, flagged on /diagnostics.

The fallback levels come from replaying the integrator's inputs through its core, which must reproduce every
recorded command bit for bit (api/fault_matrix_ros.py). 20 graph runs, 35-120 s each: 21 minutes on this 2-core
host at a load of 6-7 (2026-12-17).
"""

from __future__ import annotations

import functools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from zero_torque import assert_zero_torque_from

from edtsc_bringup.api.fault_matrix import run_case
from edtsc_bringup.api.fault_matrix_ros import ros_fault_cases, run_ros_case
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio.reader import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.cdr import FastDeserializer
from edtsc_common.config import load_config
from edtsc_common.fault_wire import unpublished_closure
from edtsc_common.faults import parse_fault
from edtsc_common.node_specs import by_name, core_nodes
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_plant.params import load_plant_params

pytestmark = [pytest.mark.ros, pytest.mark.long]

TWO_PERIODS_MS = 2 * CONTROL_PERIOD * 1e3
MAX_BODY_SLIP_DEG = 10.0
PATH_MARGIN_M = 0.5  # as the in-process rows: the fault-free run's worst plus 0.5 m
SUPPLY = load_config().values_dict()["motor.supply_voltage"]
SCENARIOS = ("dlc100", "track")
CASES = [(scenario, spec, level) for scenario in SCENARIOS for spec, level in ros_fault_cases(scenario)]
IDS = [f"{scenario}-{spec}" for scenario, spec, _ in CASES]
_ROOT = Path(tempfile.mkdtemp(prefix="edtsc-ros-matrix-"))
# The graph's nodes report their input statuses on a 0.2 s wall-clock timer (README, "ROS shell"): asserted only
# for the faults whose stale window (0.5 s of sim time, longer in wall time) that timer must see. The shorter ones
# (a burst of 10 lost driver inputs, single random wheel losses, a delayed feedback's first 4 steps) are asserted
# in process, where a status is recorded at the step it changes.
DIAGNOSED = ("imu.dropout", "imu.nan", "node.kill")


def _path(scenario: str, spec: str) -> Path:
    return _ROOT / f"{scenario}-{spec.replace('@', '_').replace(':', '_')}"


@functools.cache
def ros_case(scenario: str, spec: str):
    return run_ros_case(scenario, spec, _path(scenario, spec))


@functools.cache
def inprocess_case(scenario: str, spec: str):
    return run_case(scenario, spec)


@functools.cache
def nominal(scenario: str):
    return run_case(scenario, None)


def _is_integrator_kill(spec: str) -> bool:
    fault = parse_fault(spec)
    return fault.kind == "node.kill" and fault.node == "integrator"


def _select(predicate) -> list:
    return [pytest.param(*case, id=case_id) for case, case_id in zip(CASES, IDS, strict=True) if predicate(*case)]


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda *_: True))
def test_the_car_stays_safe_and_no_command_is_non_finite(scenario: str, spec: str, level: int | None) -> None:
    run = ros_case(scenario, spec)
    assert np.isfinite(run.commands).all()
    assert (np.abs(run.commands) <= SUPPLY).all()
    assert np.degrees(np.abs(run.body_slip)).max() < MAX_BODY_SLIP_DEG
    assert np.abs(run.path_error).max() <= np.abs(nominal(scenario).path_error).max() + PATH_MARGIN_M


# the integrator killed has no level of its own: its row is checked below (the plant's zero torque)
@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda _s, spec, _l: not _is_integrator_kill(spec)))
def test_the_fallback_is_reached_within_two_periods(scenario: str, spec: str, level: int | None) -> None:
    run = ros_case(scenario, spec)
    if level is None:
        assert (run.levels == 0).all()
        return
    assert run.reached_ms(level) <= TWO_PERIODS_MS
    assert run.levels[run.cause_step - 1] == 0
    assert run.recovery_violations() == []
    if parse_fault(spec).kind == "node.kill":  # the node stays dead: the fallback holds to the end
        assert (run.levels[run.cause_step + 1:] == level).all()
    else:
        assert run.recovered


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda *_: True))
def test_the_ros_row_equals_the_inprocess_engines(scenario: str, spec: str, level: int | None) -> None:
    """A wire fault through the relay, a killed node (its outputs relayed up to T, none after; in process the core
    is not called from T on) and the foreign publisher: the same commands, levels, losses and car."""
    ros, inprocess = ros_case(scenario, spec), inprocess_case(scenario, spec)
    assert np.array_equal(ros.commands, inprocess.commands)
    assert np.array_equal(ros.levels, inprocess.levels)
    assert ros.lost == inprocess.lost
    assert np.array_equal(ros.body_slip, inprocess.body_slip)
    assert np.array_equal(ros.path_error, inprocess.path_error)
    assert np.array_equal(ros.timed_out, inprocess.timed_out) and ros.lost_commands == inprocess.lost_commands
    assert ros.rejected_commands == inprocess.rejected_commands


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda *_: True))
def test_the_bag_holds_every_message_each_publisher_published(scenario: str, spec: str, level: int | None) -> None:
    """Each process's own count per topic (the bag's edtsc.published, written by the recorder from the files the
    publishers leave when they end) against the MCAP's records counted with the mcap library; /diagnostics is not
    counted (edtsc_common.published_counts). A killed node's outputs in the bag are the relay's (forwarded up to
    the kill), a foreign publisher's commands its own."""
    run = ros_case(scenario, spec)
    assert run.published and run.recorded
    assert run.not_recorded() == {}
    assert set(run.recorded) == set(run.published)
    steps = len(run.commands)
    for topic in (topics.CLOCK, topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER,
                  topics.GROUND_TRUTH, topics.STEP_TIMING):
        assert run.published[topic.name] == {"plant": steps}, topic.name
    fault = parse_fault(spec)
    kill_step = round(fault.start / CONTROL_PERIOD)
    if fault.kind == "node.kill":
        for name in by_name(fault.node).publishes:
            assert run.published[name] == {"fault_relay": kill_step}, name
    commands = {"fault_relay": kill_step} if _is_integrator_kill(spec) else {"integrator": steps}
    if fault.kind == "foreign.command":
        commands["foreign_publisher"] = round(fault.duration / CONTROL_PERIOD)
    assert run.published[topics.VOLTAGE.name] == commands
    for name, missing in run.unpublished.items():  # a core that did not compute published nothing, and no more
        assert sum(run.published[name].values()) == steps - missing, name


@pytest.mark.parametrize(("scenario", "spec", "level"),
                         _select(lambda _s, spec, level: level is not None and spec.split("@")[0] in DIAGNOSED))
def test_diagnostics_name_the_stale_input_and_the_level(scenario: str, spec: str, level: int) -> None:
    run = ros_case(scenario, spec)
    after = [(node, lv, msg) for k, node, lv, msg in run.statuses if k >= run.cause_step - 1]
    assert any(node == "integrator/inputs" and lv == 2 and f"fallback level {level}" in msg
               for node, lv, msg in after)
    fault = parse_fault(spec)
    if fault.kind == "imu.nan":
        return  # NaN arrives: the estimators flag their estimate invalid (the integrator names traction)
    stale, readers = ("lateral", ("yaw_controller", "torque_observer")) if fault.kind == "node.kill" else \
        ("imu", ("torque_observer", "lateral_estimator", "yaw_controller"))
    for reader in readers:
        assert any(node == f"{reader}/inputs" and lv == 2 and stale in msg for node, lv, msg in after), reader


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda _s, spec, _l: spec.startswith("node.kill")))
def test_node_kill_is_reported_and_the_bag_is_valid(scenario: str, spec: str, level: int | None) -> None:
    ros_case(scenario, spec)
    bag = _path(scenario, spec)
    data = custom_data(bag)
    node = parse_fault(spec).node
    kill_step = round(parse_fault(spec).start / CONTROL_PERIOD)
    report = json.loads(data["edtsc.node_kill"])
    assert report["node"] == node and report["step"] == kill_step and report["returncode"] == -9
    assert data["edtsc.complete"] == "true"
    steps = int(data["edtsc.steps"])
    messages = read_messages(bag)  # the reader checks every topic's count against metadata.yaml
    assert steps == len(inprocess_case(scenario, spec).commands)  # the scenario ran to its end, as in process
    for name in by_name(node).publishes:  # everything before the kill, nothing after
        assert [t for t, _ in messages[name]] == [k * STEP_NS for k in range(kill_step)], name
    silenced = unpublished_closure(by_name(node).publishes)  # and what needs it as a same-step input
    for spec_ in core_nodes():
        for name in spec_.publishes:
            if name not in silenced:
                assert len(messages[name]) == steps, name  # the rest of the graph kept going
    killed = [s for _, array in messages[topics.DIAGNOSTICS.name] for s in array.status
              if s.name == "launcher/node.kill"]
    assert len(killed) == 1 and node in killed[0].message


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda _s, spec, _l: _is_integrator_kill(spec)))
def test_killing_the_integrator_leaves_the_car_on_zero_torque(scenario: str, spec: str, level: None) -> None:
    """From the kill step k_T on, every step runs on the plant's safe command, counted and flagged: the step
    timing's deadline missed, ``plant/command_timeout`` ERROR naming the command topic from step k_T. Zero torque
    is V = K_b omega_m (eq. 2 at I = 0), not 0 V: once the current of the last command has decayed (5 L/R), the
    motor current stays inside the zero-order hold's error, K_b max|omega_m(k+1) - omega_m(k)| / R, while 0 V at
    these speeds would ask more than the inverter's current limit on every step (K_b omega_m / R > I_max: a wheel
    braked at the limit)."""
    run, bag = ros_case(scenario, spec), _path(scenario, spec)
    kill_step = round(parse_fault(spec).start / CONTROL_PERIOD)
    steps = len(run.commands)
    assert not run.timed_out[:kill_step].any() and run.timed_out[kill_step:].all()
    assert run.lost_commands == steps - kill_step
    timeouts = [(k, lv, msg) for k, node, lv, msg in run.statuses if node == "plant/command_timeout"]
    assert timeouts[0][:2] == (kill_step, 2) and topics.VOLTAGE.name in timeouts[0][2]
    assert all(lv == 2 for _, lv, _ in timeouts)
    motor = load_plant_params(run_config(scenario=scenario, mode="fis", clock="lockstep").values_dict()).motor
    omega_m = assert_zero_torque_from(bag, kill_step, motor)
    expected = motor.back_emf_mechanical * omega_m[kill_step:]  # the applied command: the back-EMF itself
    np.testing.assert_allclose(run.commands[kill_step:], expected, rtol=1e-12)


KILL = ("dlc100", next(spec for spec, _ in ros_fault_cases("dlc100") if spec.endswith(":lateral_estimator")))


def test_after_the_kill_the_torque_observer_runs_its_no_lateral_input_reference() -> None:
    """Its core replayed on the recorded inputs, the lateral estimate of the previous step (None from the kill on),
    reproduces every recorded traction estimate bit for bit."""
    ros_case(*KILL)
    raw = read_messages(_path(*KILL), raw=True)
    spec = by_name("torque_observer")

    def by_step(topic):
        deserialize = FastDeserializer(topic).deserialize
        return {stamp // STEP_NS: value for stamp, value in (deserialize(bytes(r)) for _, r in raw[topic.name])}

    inputs = [by_step(topic) for _, topic in spec.inputs]
    lateral, traction = by_step(topics.LATERAL), by_step(topics.TRACTION)
    core = spec.build_core(run_config(scenario="dlc100", mode="fis", clock="lockstep").values_dict())
    kill_step = round(parse_fault(KILL[1]).start / CONTROL_PERIOD)
    for k in sorted(traction):
        estimate = core.step(*(values[k] for values in inputs), lateral.get(k - 1))
        assert estimate == traction[k], k
    assert max(traction) > kill_step + 100 and kill_step - 1 in lateral and kill_step not in lateral


@pytest.mark.parametrize(("scenario", "spec", "level"), _select(lambda _s, spec, _l: spec.startswith("foreign")))
def test_a_foreign_publisher_through_the_launcher_is_rejected_and_counted(scenario: str, spec: str,
                                                                          level: None) -> None:
    """Every command of the foreign publisher's window (D / dt of them) rejected and counted by the plant, as in
    process; the integrator's commands and levels equal the in-process engine's (test above) and the car's
    ground truth the fault-free run's (its path and slip)."""
    ros = ros_case(scenario, spec)
    expected = round(parse_fault(spec).duration / CONTROL_PERIOD)
    assert ros.rejected_commands == inprocess_case(scenario, spec).rejected_commands == expected
    assert np.array_equal(ros.body_slip, nominal(scenario).body_slip)
    assert np.array_equal(ros.path_error, nominal(scenario).path_error)

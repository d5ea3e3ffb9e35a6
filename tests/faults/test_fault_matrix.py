"""The fault matrix (issue 15), in process, mode fis: per fault on dlc100 and track, no non-finite command, the
fallback level reached within 2 control periods of its cause, recovery by the rule (not before
``fallback.recovery_time`` of fresh inputs, then at most ``fallback.recovery_rate`` per second), no spin
(|beta| < 10 deg), a bounded path error, /diagnostics statuses naming the stale input and the level, every
command inside the command gate's limits (recomputed from the bag: gate_oracle.py) and every published message in
the bag (per topic and publisher: the engine's count against the MCAP's records). A foreign command publisher is
rejected by the plant and changes nothing.

A short subset runs in the default suite; the rest is long-marked (``make test-long``).
"""

from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from gate_oracle import audit, gate_inputs

from edtsc_bringup.api.fault_matrix import fault_cases, run_case
from edtsc_bringup.bagio.reader import read_messages
from edtsc_common import topics
from edtsc_common.config import load_config
from edtsc_common.faults import parse_fault
from edtsc_common.run import CONTROL_PERIOD

TWO_PERIODS_MS = 2 * CONTROL_PERIOD * 1e3
MAX_BODY_SLIP_DEG = 10.0  # issue 15: no spin
# path error bound: the fault-free run's worst plus 0.5 m. An engineering bound for "stays on the road" (a car that
# loses its stability control or its torque for up to half a second), not a standard's figure
PATH_MARGIN_M = 0.5
SHORT = {("dlc100", "imu.dropout"), ("dlc100", "driver.burst_loss"), ("dlc100", "wheels.loss")}
# which node reports which input stale, by the topic the fault acts on (node_specs)
READERS = {"/imu/data": ("imu", ("torque_observer", "lateral_estimator", "yaw_controller")),
           "/wheels/speed": ("wheels", ("torque_observer", "lateral_estimator", "yaw_controller")),
           "/driver/input": ("driver", ("torque_observer", "lateral_estimator", "yaw_controller", "slip_controller")),
           "/motors/feedback": ("feedback", ("torque_observer", "lateral_estimator"))}
SUPPLY = load_config().values_dict()["motor.supply_voltage"]
BAGS = Path(tempfile.mkdtemp(prefix="edtsc-fault-matrix-"))  # each case's bag, for the gate and count checks
atexit.register(shutil.rmtree, BAGS, True)


@functools.cache
def nominal(scenario: str):
    return run_case(scenario, None)


@functools.cache
def case(scenario: str, spec: str):
    return run_case(scenario, spec, bag=BAGS / f"{scenario}-{spec.replace(':', '_')}")


def _params():
    out = []
    for scenario in ("dlc100", "track"):
        for spec, level in fault_cases(scenario):
            marks = () if (scenario, spec.split("@")[0]) in SHORT else (pytest.mark.long,)
            out.append(pytest.param(scenario, spec, level, marks=marks, id=f"{scenario}-{spec}"))
    return out


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_the_car_stays_safe_and_no_command_is_non_finite(scenario: str, spec: str, level: int | None) -> None:
    run = case(scenario, spec)
    assert np.isfinite(run.commands).all()
    assert (np.abs(run.commands) <= SUPPLY).all()
    assert np.degrees(np.abs(run.body_slip)).max() < MAX_BODY_SLIP_DEG
    assert np.abs(run.path_error).max() <= np.abs(nominal(scenario).path_error).max() + PATH_MARGIN_M


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_the_fallback_is_reached_within_two_periods_and_recovers_by_the_rule(scenario: str, spec: str,
                                                                            level: int | None) -> None:
    run = case(scenario, spec)
    if level is None:  # a bias or a frozen wheel arrives finite and on time: no input can be called stale
        assert (run.levels == 0).all()
        return
    assert run.reached_ms(level) <= TWO_PERIODS_MS
    assert run.levels[run.cause_step - 1] == 0  # not before its cause
    assert run.recovery_violations() == []
    assert run.recovered  # the fault ends: back to NORMAL (through RECOVERY's slew)


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_every_steps_fallback_level_is_on_the_wire(scenario: str, spec: str, level: int | None) -> None:
    """/control/fis ``fallback_level``: per step, the level of the integrator's own fallback chain."""
    run = case(scenario, spec)
    fis = read_messages(run.bag, [topics.FIS.name])[topics.FIS.name]
    assert [message.fallback_level for _, message in fis] == run.levels.tolist()


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_diagnostics_name_the_stale_input_and_the_level(scenario: str, spec: str, level: int | None) -> None:
    run = case(scenario, spec)
    fault = parse_fault(spec)
    integrator = [(k, lv, msg) for k, node, lv, msg in run.statuses if node == "integrator"]
    if level is None:
        assert [lv for _, lv, _ in integrator] == [0]  # one OK at the start, nothing after
        return
    reached = run.cause_step + round(run.reached_ms(level) / (CONTROL_PERIOD * 1e3))
    errors = [(k, msg) for k, lv, msg in integrator if lv == 2 and k == reached]
    assert errors and f"fallback level {level}" in errors[0][1]
    assert integrator[-1][1] == 0  # OK again after recovery
    if fault.kind == "imu.nan":
        return  # NaN arrives: the estimators flag their estimate invalid (the integrator names traction)
    name, nodes = READERS[fault.topic]
    for node in nodes:
        stale = [msg for k, n, lv, msg in run.statuses if n == node and lv == 2 and k >= run.cause_step]
        assert stale and name in stale[0], node


def test_a_fault_free_run_never_leaves_normal() -> None:
    run = nominal("dlc100")
    assert (run.levels == 0).all() and not run.caused.any()
    assert [(s[0], s[2]) for s in run.statuses] == [(0, 0)] * 5  # every core node OK once, at the start


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_every_command_is_inside_the_command_gates_limits(scenario: str, spec: str, level: int | None) -> None:
    run = case(scenario, spec)
    values = load_config(scenario=scenario, overrides={"run.mode": "fis", "run.seed": 1}).values_dict()
    found = audit(gate_inputs(run.bag, values, (parse_fault(spec),)), values)
    assert found.violations == []
    steps = len(run.commands)
    assert found.checked["window"] == 2 * steps and found.checked["slew"] == 2 * (steps - 1)
    # the correction bound applies while the driver input is usable: every step but those of a driver loss
    unchecked = 2 * steps - found.checked["correction"]
    assert unchecked == (0 if parse_fault(spec).kind != "driver.burst_loss" else 2 * (parse_fault(spec).count - 1))


@pytest.mark.parametrize(("scenario", "spec", "level"), _params())
def test_the_bag_holds_every_message_each_publisher_published(scenario: str, spec: str, level: int | None) -> None:
    run = case(scenario, spec)
    assert run.not_recorded() == {}
    assert set(run.recorded) == set(run.published)
    steps = len(run.commands)
    for topic in (topics.CLOCK, topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER,
                  topics.GROUND_TRUTH, topics.STEP_TIMING):
        assert run.published[topic.name] == {"plant": steps}, topic.name  # the bag records what was published
    foreign = round(parse_fault(spec).duration / CONTROL_PERIOD) if parse_fault(spec).kind == "foreign.command" else 0
    assert run.published[topics.VOLTAGE.name] == {"integrator": steps, **({"foreign": foreign} if foreign else {})}
    for name, missing in run.unpublished.items():  # a core that did not compute published nothing, and no more
        publisher = next(iter(run.published[name]))
        assert run.published[name] == {publisher: steps - missing}, name


@pytest.mark.parametrize("scenario", [pytest.param(s, marks=pytest.mark.long) for s in ("dlc100", "track")])
def test_a_foreign_command_publisher_is_rejected_and_changes_nothing(scenario: str) -> None:
    spec = next(s for s, _ in fault_cases(scenario) if s.startswith("foreign.command"))
    run, clean = case(scenario, spec), nominal(scenario)
    assert run.rejected_commands == round(parse_fault(spec).duration / CONTROL_PERIOD)
    assert np.array_equal(run.commands, clean.commands)  # the integrator's commands, bit for bit
    assert np.array_equal(run.body_slip, clean.body_slip) and np.array_equal(run.path_error, clean.path_error)
    integrity = [(lv, msg) for _k, node, lv, msg in run.statuses if node == "plant/command_integrity"]
    assert integrity and all(lv == 2 for lv, _ in integrity)
    assert integrity[-1][1].startswith(f"{run.rejected_commands} command(s) on /motors/voltage_command")

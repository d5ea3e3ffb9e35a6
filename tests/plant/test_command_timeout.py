"""The inverters' command timeout (edtsc_plant/command_timeout.py, issue 15), without rclpy: the safe command
against eq. 2 (zero current at the state, not 0 V), and the timeout record's rules (lockstep notices, the
realtime age limit, the counts and the /diagnostics status it reports)."""

from __future__ import annotations

import pytest

from edtsc_common.command_token import REPORT_PERIOD_STEPS
from edtsc_common.config import load_config
from edtsc_common.signals import MotorCurrent, MotorVoltage
from edtsc_plant.command_timeout import CommandTimeout, lost_step_timing, safe_command
from edtsc_plant.params import load_plant_params
from edtsc_plant.simulator import PlantSimulator

# Table III and config/motor.yaml, written out so the test does not take them from the code under test
R, K_B, G, I_MAX = 7.0e-3, 0.4, 0.25, 400.0
TOPIC = "/motors/voltage_command"


@pytest.fixture(scope="module")
def plant_at_speed() -> PlantSimulator:
    """dlc100's plant after 0.5 s of a steady 250 V: the motors turn at about 450 rad/s."""
    plant = PlantSimulator(load_plant_params(load_config(scenario="dlc100")), seed=1)
    for _ in range(100):
        plant.step(MotorVoltage(250.0, 250.0))
    return plant


def test_the_safe_voltage_is_the_back_emf_that_drives_no_current(plant_at_speed: PlantSimulator) -> None:
    """Eq. 2, L dI/dt = V - R I - K_b omega_m: at I = 0 the command with dI/dt = 0 is V = K_b omega_m (to 1e-9 V),
    hundreds of volts at speed, where 0 V would ask -K_b omega_m / R, far beyond the inverter's limit."""
    truth = plant_at_speed.ground_truth()
    command = safe_command(plant_at_speed, "voltage")
    for volts, omega_m in zip((command.left, command.right), truth.motor_speed, strict=True):
        assert volts == pytest.approx(K_B * omega_m, abs=1e-9)
        assert omega_m == pytest.approx(truth.wheel_speed[2] / G, rel=0.01)  # sanity: the gear, omega_w = G omega_m
        assert volts > 150.0 and K_B * omega_m / R > 50 * I_MAX


@pytest.mark.parametrize("interface", ["voltage", "current"])
def test_held_for_a_few_periods_the_safe_command_takes_the_current_to_zero(interface: str) -> None:
    """From 250 V of drive (hundreds of amperes), 20 periods (9 L/R) of the safe command leave the current within
    the zero-order hold's error: K_b times the shaft-speed change of one period over R (a few amperes)."""
    plant = PlantSimulator(load_plant_params(load_config(scenario="dlc100")), seed=1)
    for _ in range(100):
        plant.step(MotorVoltage(250.0, 250.0))
    assert min(abs(i) for i in plant.ground_truth().motor_current) > 100.0
    speeds = []
    for _ in range(20):
        command = safe_command(plant, interface)
        assert isinstance(command, MotorCurrent if interface == "current" else MotorVoltage)
        speeds.append(plant.ground_truth().motor_speed)
        plant.step(command)
    truth = plant.ground_truth()
    change = max(abs(a - b) for a, b in zip(speeds[-1], truth.motor_speed, strict=True))
    for current in truth.motor_current:
        assert abs(current) <= K_B * change / R + 1e-6


def test_lockstep_a_noticed_step_is_lost_and_reported_at_once() -> None:
    timeout = CommandTimeout(TOPIC, 0.1)
    assert timeout.status()[0] == 0 and not timeout.withheld(5)
    timeout.withhold(5)  # a notice may come before the plant waits for the step
    assert timeout.withheld(5) and not timeout.withheld(4)
    timeout.applied(4)
    assert not timeout.report_due(4)
    timeout.lose(5)
    assert not timeout.withheld(5) and timeout.lost == 1 and timeout.active
    assert timeout.report_due(5) and not timeout.report_due(6)  # at the first loss, not again at once
    level, message, values = timeout.status()
    assert level == 2 and TOPIC in message and "step 5" in message and "zero torque" in message
    assert values["lost_commands"] == "1" and values["command_topic"] == TOPIC


def test_a_growing_count_is_reported_once_a_second_and_a_recovery_at_once() -> None:
    timeout = CommandTimeout(TOPIC, 0.1)
    due = []
    for step in range(10, 10 + 2 * REPORT_PERIOD_STEPS + 5):
        timeout.lose(step)
        if timeout.report_due(step):
            due.append(step)
    assert due == [10, REPORT_PERIOD_STEPS, 2 * REPORT_PERIOD_STEPS]
    assert timeout.lost == 2 * REPORT_PERIOD_STEPS + 5 and timeout.first_lost_step == 10
    timeout.applied(1000)
    assert timeout.report_due(1001) and not timeout.active
    level, message, values = timeout.status()
    assert level == 1 and "back at step 1000" in message and values["resumed_step"] == "1000"


def test_realtime_a_command_older_than_the_timeout_has_expired() -> None:
    timeout = CommandTimeout(TOPIC, 0.1)
    arrival = 1_000_000_000
    assert not timeout.expired(arrival + 100_000_000, arrival)  # exactly the timeout: still held
    assert timeout.expired(arrival + 100_000_001, arrival)
    assert not timeout.expired(arrival + 10**12, None)  # no command yet: nothing to lose
    with pytest.raises(ValueError, match=r"plant\.command_timeout"):
        CommandTimeout(TOPIC, 0.0)


def test_a_lost_step_timing_says_no_command_was_applied() -> None:
    timing = lost_step_timing(7)
    assert (timing.step, timing.command_age, timing.deadline_missed, timing.command_step) == (7, -1.0, True, 0)


def test_the_timeout_is_a_configured_key_with_unit_and_source() -> None:
    entry = load_config()["plant.command_timeout"]
    assert entry.unit == "s" and entry.value > 0 and "inverter" in entry.source

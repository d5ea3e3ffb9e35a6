"""The voltage integrator: modes, the N_z split against the motor/tyre physics, FIS actuation, saturation,
non-finite inputs, and the factory used by the nodes and the in-process engine."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import astuple

import numpy as np
import pytest

from edtsc_common.config import default_config_dir, read_yaml_tree
from edtsc_common.errors import ParameterError
from edtsc_common.signals import DriverInput, SlipControl, TractionEstimate, WheelSpeeds, YawControl
from edtsc_control.differential import differential_voltages
from edtsc_control.factory import make_slip_controller, make_voltage_integrator, make_yaw_controller
from edtsc_control.fis import MamdaniFis
from edtsc_control.integrator import INPUT_CHECKS, VoltageIntegrator, _usable
from edtsc_control.params import ControlParams

# the paper's FIS (the issue-12 input shaping and the slip PID under it off: test_fis_input_shaping.py)
_DEFAULT = ControlParams.default()
PARAMS = dataclasses.replace(_DEFAULT, fis=dataclasses.replace(
    _DEFAULT.fis, yaw_integral_gain=0.0, reference_feedforward_time=0.0, slip_pid_weight=0.0,
    schedule_speed_exponent=0.0, yaw_error_filter_time_constant=0.0))
VEH, MOTOR, FISP = PARAMS.vehicle, PARAMS.motor, PARAMS.fis
# the control law's tests call control_step (steps 1-4, before the command gate); where a test needs step(), the
# gate is opened so that it passes the law's command (the gate itself: test_command_gate.py, test_integrator_gate.py)
OPEN_GATE = dataclasses.replace(PARAMS, motor=dataclasses.replace(MOTOR, max_current=1e9), gate=dataclasses.replace(
    PARAMS.gate, max_voltage_step=1e9, correction_current_limits=(1e12,) * len(PARAMS.gate.correction_current_limits)))
FIS = MamdaniFis(FISP)

DRIVER = DriverInput(steering_angle=0.04, throttle=0.3, voltage_demand=180.0)
YAW = YawControl(yaw_rate_reference=0.3, yaw_rate_error=-0.12, yaw_moment=400.0)
SLIP = SlipControl(slip_ratio_reference=0.1, voltage_correction_left=-0.4, voltage_correction_right=-0.1)
TRACTION = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.18, 0.06, 20.0)


def differential(driver: DriverInput = DRIVER) -> tuple[float, float]:
    return differential_voltages(driver.voltage_demand, driver.steering_angle, wheelbase=VEH.wheelbase,
                                 track_width=VEH.track_width, max_steering_angle=PARAMS.integrator.max_steering_angle)


def test_off_mode_is_the_differential_action_alone() -> None:
    command, fis = VoltageIntegrator(PARAMS, mode="off").control_step(DRIVER, YAW, SLIP, TRACTION)
    assert (command.left, command.right) == differential()
    assert (fis.correction_left, fis.correction_right) == (0.0, 0.0)
    assert fis.input_slip_ratio_left == pytest.approx(0.18 / FISP.slip_ratio_range, rel=1e-12)  # still reported


def steady_state_current(extra_voltage: float, speed: float) -> float:
    """Extra motor current [A] that an extra voltage makes at steady state with the tyre gripping, solved from
    the motor and tyre laws one by one: V = R I + K_b omega_m (eq. 2 at rest), F = K_t I / (G r), the tyre carries
    F with slip lambda = F / C_x, and omega_m = v (1 + lambda) / (r G) for small slip (eq. 19)."""
    k_b = MOTOR.pole_pairs * MOTOR.back_emf_constant
    force_per_amp = MOTOR.torque_constant / (MOTOR.gear_ratio * VEH.wheel_radius)
    back_emf_per_newton = k_b * speed / (PARAMS.integrator.longitudinal_slip_stiffness * VEH.wheel_radius
                                         * MOTOR.gear_ratio)
    return extra_voltage / (MOTOR.resistance + back_emf_per_newton * force_per_amp)


@pytest.mark.parametrize("speed", [0.0, 20.0, 27.8])
def test_independent_split_makes_the_demanded_yaw_moment_at_steady_state(speed: float) -> None:
    # Each current makes F = K_t I / (G r) at its tyre; N_z = (t / 2) (F_R - F_L).
    no_slip = SlipControl(0.1, 0.0, 0.0)
    traction = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.02, 0.02, speed)
    command, _ = VoltageIntegrator(PARAMS, mode="independent").control_step(DRIVER, YAW, no_slip, traction)
    base_left, base_right = differential()
    current_left = steady_state_current(command.left - base_left, speed)
    current_right = steady_state_current(command.right - base_right, speed)
    to_force = MOTOR.torque_constant / (MOTOR.gear_ratio * VEH.wheel_radius)
    yaw_moment = 0.5 * VEH.track_width * to_force * (current_right - current_left)
    assert yaw_moment == pytest.approx(YAW.yaw_moment, rel=1e-9)
    assert current_left == pytest.approx(-current_right, rel=1e-12)  # split symmetrically


def test_volts_per_ampere_is_the_resistance_at_rest_and_rises_with_speed() -> None:
    integrator = VoltageIntegrator(PARAMS, mode="off")
    assert integrator.volts_per_ampere(0.0) == MOTOR.resistance
    assert 1.0 / steady_state_current(1.0, 27.8) == pytest.approx(integrator.volts_per_ampere(27.8), rel=1e-12)
    assert integrator.volts_per_ampere(27.8) > 10.0 * MOTOR.resistance  # the slip compliance dominates at speed


def test_independent_mode_adds_the_slip_corrections_naively() -> None:
    integrator = VoltageIntegrator(PARAMS, mode="independent")
    with_slip, _ = integrator.control_step(DRIVER, YAW, SLIP, TRACTION)
    without, _ = integrator.control_step(DRIVER, YAW, SlipControl(0.1, 0.0, 0.0), TRACTION)
    assert with_slip.left - without.left == pytest.approx(SLIP.voltage_correction_left, abs=1e-12)
    assert with_slip.right - without.right == pytest.approx(SLIP.voltage_correction_right, abs=1e-12)


def test_fis_mode_adds_gain_times_correction_in_units_of_full_scale_current() -> None:
    # with equal yaw and traction gains the split FIS actuation is exactly the paper's single-gain form
    paper_params = dataclasses.replace(PARAMS, fis=dataclasses.replace(FISP, traction_gain=FISP.gain))
    command, fis = VoltageIntegrator(paper_params, mode="fis").control_step(DRIVER, YAW, SLIP, TRACTION)
    e, s_left, s_right = -0.12 / FISP.yaw_rate_error_range, 0.18 / FISP.slip_ratio_range, 0.06 / FISP.slip_ratio_range
    assert (fis.input_yaw_rate_error, fis.input_slip_ratio_left, fis.input_slip_ratio_right) == pytest.approx(
        (e, s_left, s_right), rel=1e-12)
    expected_left, expected_right = FIS.evaluate(e, s_left, s_right)
    assert (fis.correction_left, fis.correction_right) == (expected_left, expected_right)
    base_left, base_right = differential()
    # one unit of V_corr asks for gain x I_fs of current at steady state
    volts = FISP.gain * FISP.full_scale_current / steady_state_current(1.0, TRACTION.vehicle_speed)
    assert command.left == pytest.approx(base_left + volts * expected_left, abs=1e-12)
    assert command.right == pytest.approx(base_right + volts * expected_right, abs=1e-12)


def test_traction_gain_scales_only_the_common_part_of_the_two_corrections() -> None:
    base_left, base_right = differential()
    deltas = {}
    for traction_gain in (0.0, 1.0, 2.0):
        params = dataclasses.replace(PARAMS, fis=dataclasses.replace(FISP, traction_gain=traction_gain))
        command, fis = VoltageIntegrator(params, mode="fis").control_step(DRIVER, YAW, SLIP, TRACTION)
        deltas[traction_gain] = (command.left - base_left, command.right - base_right)
    amps = FISP.full_scale_current / steady_state_current(1.0, TRACTION.vehicle_speed)
    common = 0.5 * (fis.correction_left + fis.correction_right)
    # the differential part (the yaw moment) is the same whatever the traction gain
    for delta_left, delta_right in deltas.values():
        assert delta_right - delta_left == pytest.approx(
            FISP.gain * amps * (fis.correction_right - fis.correction_left), abs=1e-9)
    # the common part grows linearly with the traction gain, and is zero at zero gain
    assert sum(deltas[0.0]) == pytest.approx(0.0, abs=1e-9)
    assert sum(deltas[2.0]) == pytest.approx(2.0 * sum(deltas[1.0]), abs=1e-9)
    assert sum(deltas[1.0]) == pytest.approx(2.0 * amps * common, abs=1e-9)


def test_fis_mode_turns_under_rotation_into_a_counter_clockwise_moment() -> None:
    # gamma_err < 0, little slip: the right motor gains, the left loses, so N_z = (t/2)(F_R - F_L) > 0.
    low_slip = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0)
    command, _ = VoltageIntegrator(PARAMS, mode="fis").control_step(DRIVER, YAW, SLIP, low_slip)
    base_left, base_right = differential()
    assert command.right - base_right > 0.0 > command.left - base_left


def test_fis_mode_cuts_both_motors_alike_for_straight_line_wheelspin() -> None:
    spinning = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.35, 0.35, 15.0)
    straight = DriverInput(0.0, 1.0, 150.0)
    no_error = YawControl(0.0, 0.0, 0.0)
    command, _ = VoltageIntegrator(PARAMS, mode="fis").control_step(straight, no_error, SLIP, spinning)
    assert command.left == pytest.approx(command.right, abs=1e-12)
    assert command.left < 150.0


def test_fis_ignores_the_yaw_rate_error_at_walking_pace() -> None:
    slow = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5 * FISP.min_speed)
    _, fis = VoltageIntegrator(PARAMS, mode="fis").control_step(DRIVER, YAW, SLIP, slow)
    assert fis.input_yaw_rate_error == 0.0
    assert fis.correction_left == pytest.approx(fis.correction_right, abs=1e-12)


def test_mode_can_switch_between_steps() -> None:
    integrator = VoltageIntegrator(PARAMS, mode="off")
    results = {}
    for mode in ("off", "independent", "fis", "off"):
        integrator.mode = mode
        results.setdefault(mode, []).append(integrator.control_step(DRIVER, YAW, SLIP, TRACTION)[0])
    for mode in ("independent", "fis"):
        fresh = VoltageIntegrator(PARAMS, mode=mode).control_step(DRIVER, YAW, SLIP, TRACTION)[0]
        assert results[mode][0] == fresh
    assert results["off"][0] == results["off"][1]
    # the three modes give three different commands (signal values are not hashable: compare their fields)
    assert len({astuple(results["off"][0]), astuple(results["independent"][0]), astuple(results["fis"][0])}) == 3
    with pytest.raises(ValueError, match="mode must be one of"):
        integrator.mode = "on"


@pytest.mark.parametrize("mode", ["off", "independent", "fis"])
@pytest.mark.parametrize("demand", [450.0, -450.0])
def test_output_is_saturated_to_the_supply(mode: str, demand: float) -> None:
    command, _ = VoltageIntegrator(PARAMS, mode=mode).control_step(DriverInput(0.1, 1.0, demand), YAW, SLIP, TRACTION)
    assert abs(command.left) <= MOTOR.supply_voltage and abs(command.right) <= MOTOR.supply_voltage
    assert math.copysign(MOTOR.supply_voltage, demand) in (command.left, command.right)


def test_non_finite_driver_input_starts_the_ramp_to_zero_torque_from_the_last_command() -> None:
    # through step(), with the gate opened (its limits: test_integrator_gate.py)
    integrator = VoltageIntegrator(OPEN_GATE, mode="fis")
    good, _ = integrator.step(DRIVER, YAW, SLIP, TRACTION)
    # level 2 (fallback.py): the entry step's share is 1, so the first fallback command is the last good one
    assert integrator.step(DriverInput(0.04, 0.3, math.nan), YAW, SLIP, TRACTION)[0] == good
    assert integrator.fallback.level.name == "ZERO_TORQUE" and integrator.fallback.causes == ("driver",)
    assert integrator.step(DriverInput(math.inf, 0.3, 180.0), YAW, SLIP, TRACTION)[0] != good
    assert integrator.rejected_inputs == 2


@pytest.mark.parametrize("mode", ["independent", "fis"])
def test_non_finite_controller_input_falls_back_to_the_differential_action(mode: str) -> None:
    integrator = VoltageIntegrator(PARAMS, mode=mode)
    bad_yaw = YawControl(0.3, math.nan, math.inf)
    bad_slip = SlipControl(0.1, math.nan, -0.1)
    bad_traction = TractionEstimate(0.0, 0.0, 0.0, 0.0, math.inf, 0.06, 20.0)
    command, fis = integrator.control_step(DRIVER, bad_yaw, bad_slip, bad_traction)
    assert (command.left, command.right) == differential()
    assert integrator.rejected_inputs == 1
    assert all(math.isfinite(v) for v in (fis.correction_left, fis.correction_right, fis.input_yaw_rate_error,
                                          fis.input_slip_ratio_left, fis.input_slip_ratio_right))


def test_random_non_finite_inputs_never_reach_the_plant() -> None:
    rng = np.random.default_rng(9)
    specials = np.array([math.nan, math.inf, -math.inf])
    integrator = VoltageIntegrator(PARAMS, mode="fis")
    for k in range(300):
        values = rng.uniform(-300.0, 300.0, 12)
        values[rng.random(12) < 0.2] = rng.choice(specials)
        integrator.mode = ("off", "independent", "fis")[k % 3]
        command, fis = integrator.step(DriverInput(*values[0:3]), YawControl(*values[3:6]),
                                       SlipControl(*values[6:9]), TractionEstimate(0.0, 0.0, 0.0, 0.0, *values[9:12]))
        assert all(math.isfinite(v) and abs(v) <= MOTOR.supply_voltage for v in (command.left, command.right))
        assert all(math.isfinite(v) for v in (fis.correction_left, fis.correction_right, fis.input_yaw_rate_error))


def test_factory_builds_the_cores_with_run_mode_and_names_a_bad_mode() -> None:
    values = {}
    for path in sorted(default_config_dir().glob("*.yaml")):
        values.update({k: e.value for k, e in read_yaml_tree(path).items()})
    assert make_voltage_integrator({**values, "run.mode": "independent"}).mode == "independent"
    assert make_yaw_controller(values).dt == 0.005 and make_slip_controller(values).dt == 0.005
    with pytest.raises(ParameterError, match=r"^run\.mode: must be one of"):
        make_voltage_integrator({**values, "run.mode": "fuzzy"})


_FINITE_INPUTS = {
    "driver": DriverInput(steering_angle=0.01, throttle=0.5, voltage_demand=120.0),
    "yaw": YawControl(yaw_rate_reference=0.1, yaw_rate_error=-0.01, yaw_moment=50.0),
    "slip": SlipControl(slip_ratio_reference=0.1, voltage_correction_left=-1.0, voltage_correction_right=0.0),
    "traction": TractionEstimate(1.0, 1.0, 100.0, 100.0, 0.02, 0.03, 20.0),
    "wheels": WheelSpeeds(front_left=60.0, front_right=60.0, rear_left=61.0, rear_right=61.0),
}


@pytest.mark.parametrize("name", sorted(INPUT_CHECKS))
def test_an_input_is_unusable_with_any_checked_field_non_finite_or_flagged_invalid(name: str) -> None:
    # the integrator's usability rule (module docstring, Faults), field by field: missing, NaN, +-inf, valid False
    value = _FINITE_INPUTS[name]
    assert _usable(name, value) is True
    assert not _usable(name, None)
    for field in INPUT_CHECKS[name]:
        for bad in (math.nan, math.inf, -math.inf):
            assert not _usable(name, dataclasses.replace(value, **{field: bad})), (field, bad)
    unchecked = [f.name for f in dataclasses.fields(value) if f.name not in (*INPUT_CHECKS[name], "valid")]
    for field in unchecked:  # a field the rule does not read does not make it unusable
        assert _usable(name, dataclasses.replace(value, **{field: math.nan})), field
    if name == "traction":
        assert not _usable(name, dataclasses.replace(value, valid=False))

"""The issue-12 extensions of the FIS integrator (integrator.py): PI-shaped yaw input, reference-rate
feedforward, speed schedule and the slip PID under the FIS, each checked against its defining equation with the
others off, and the paper's FIS when all are off."""

from __future__ import annotations

import dataclasses

import pytest

from edtsc_common.signals import DriverInput, SlipControl, TractionEstimate, YawControl
from edtsc_control.integrator import VoltageIntegrator
from edtsc_control.params import ControlParams

DEFAULT = ControlParams.default()
PAPER_FIS = dataclasses.replace(DEFAULT.fis, yaw_integral_gain=0.0, reference_feedforward_time=0.0,
                                slip_pid_weight=0.0, schedule_speed_exponent=0.0, yaw_integral_leak_time=0.0)
DT = 0.005
DRIVER = DriverInput(steering_angle=0.02, throttle=0.3, voltage_demand=150.0)
TRACTION = TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.04, 0.04, 20.0)
NO_SLIP = SlipControl(0.1, 0.0, 0.0)


def integrator(**fis: float) -> VoltageIntegrator:
    return VoltageIntegrator(dataclasses.replace(DEFAULT, fis=dataclasses.replace(PAPER_FIS, **fis)), mode="fis",
                             dt=DT)


def test_all_extensions_off_is_the_paper_fis_on_the_raw_error() -> None:
    shaped = integrator()
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.013, yaw_moment=0.0)
    for _ in range(50):
        assert shaped.shaped_yaw_rate_error(yaw, 20.0) == 0.013


def test_integral_action_adds_k_i_times_the_integrated_error() -> None:
    k_i, error = 8.0, 0.004  # [1/s], [rad/s]: far from the clip (range 0.7 rad/s by default)
    shaped = integrator(yaw_integral_gain=k_i)
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=error, yaw_moment=0.0)
    for n in range(1, 101):
        value = shaped.shaped_yaw_rate_error(yaw, 20.0)
        assert value == pytest.approx(error * (1.0 + k_i * n * DT), rel=1e-12)  # backward Euler


def test_integral_does_not_wind_up_beyond_the_error_range_and_resets_at_walking_pace() -> None:
    k_i = 20.0
    shaped = integrator(yaw_integral_gain=k_i)
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.3, yaw_moment=0.0)
    for _ in range(2000):
        value = shaped.shaped_yaw_rate_error(yaw, 20.0)
    # conditional integration stops once the shaped input reaches the clip; k_I S never exceeds the range
    assert k_i * shaped.yaw_error_integral <= PAPER_FIS.yaw_rate_error_range + 1e-12
    assert value <= 0.3 + PAPER_FIS.yaw_rate_error_range + 1e-12
    shaped.shaped_yaw_rate_error(yaw, 0.5 * DEFAULT.yaw_controller.min_speed)
    assert shaped.yaw_error_integral == 0.0


def test_feedforward_subtracts_t_ff_times_the_filtered_reference_rate() -> None:
    t_ff, slope = 0.03, 0.8  # [s], [rad/s^2] reference ramp
    shaped = integrator(reference_feedforward_time=t_ff)
    value = 0.0
    for n in range(400):  # 2 s = 100 filter time constants: settled
        yaw = YawControl(yaw_rate_reference=slope * n * DT, yaw_rate_error=0.0, yaw_moment=0.0)
        value = shaped.shaped_yaw_rate_error(yaw, 20.0)
    # backward Euler of s / (tau s + 1): (tau + dt) r_k = tau r_k-1 + (gamma_k - gamma_k-1); on a ramp r settles
    # where r dt = slope dt, i.e. at the slope itself
    assert value == pytest.approx(-t_ff * slope, rel=1e-9)


@pytest.mark.parametrize(("speed", "exponent"), [(10.0, 1.0), (30.0, 0.5), (1.0, 1.0), (25.0, -0.5)])
def test_speed_schedule_scales_the_yaw_input(speed: float, exponent: float) -> None:
    shaped = integrator(schedule_speed_exponent=exponent)
    v_s, v_min = PAPER_FIS.schedule_reference_speed, DEFAULT.yaw_controller.min_speed
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.01, yaw_moment=0.0)
    assert shaped.shaped_yaw_rate_error(yaw, speed) == pytest.approx(0.01 * (v_s / max(speed, v_min)) ** exponent,
                                                                       rel=1e-12)


def test_slip_pid_under_the_fis_adds_its_weighted_cuts() -> None:
    slip = SlipControl(0.1, -12.0, -3.0)
    yaw = YawControl(yaw_rate_reference=0.1, yaw_rate_error=0.0, yaw_moment=0.0)
    without, _ = integrator().control_step(DRIVER, yaw, slip, TRACTION)
    weighted, _ = integrator(slip_pid_weight=0.5).control_step(DRIVER, yaw, slip, TRACTION)
    assert weighted.left - without.left == pytest.approx(-6.0, abs=1e-9)
    assert weighted.right - without.right == pytest.approx(-1.5, abs=1e-9)


def test_a_mode_switch_resets_the_shaping_state() -> None:
    shaped = integrator(yaw_integral_gain=5.0)
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.01, yaw_moment=0.0)
    for _ in range(10):
        shaped.control_step(DRIVER, yaw, NO_SLIP, TRACTION)
    assert shaped.yaw_error_integral != 0.0
    shaped.mode = "off"
    assert shaped.yaw_error_integral == 0.0 and shaped.reference_rate == 0.0


def test_a_non_finite_reference_in_fis_mode_falls_back_to_the_differential_action() -> None:
    shaped = integrator(reference_feedforward_time=0.03)
    yaw = YawControl(yaw_rate_reference=float("nan"), yaw_rate_error=0.01, yaw_moment=0.0)
    command, _ = shaped.control_step(DRIVER, yaw, NO_SLIP, TRACTION)
    off, _ = VoltageIntegrator(DEFAULT, mode="off", dt=DT).control_step(DRIVER, yaw, NO_SLIP, TRACTION)
    assert (command.left, command.right) == (off.left, off.right)
    assert shaped.rejected_inputs == 1


def test_a_leaky_integral_settles_at_the_error_times_its_leak_time() -> None:
    # S_n = a S_n-1 + e dt with a = exp(-dt / tau): S_n = e dt (1 - a^n) / (1 - a), which tends to
    # e dt / (1 - exp(-dt / tau)) ~ e tau (1 + dt / (2 tau)) instead of growing without bound
    import math

    k_i, error, tau = 8.0, 0.004, 0.2
    shaped = integrator(yaw_integral_gain=k_i, yaw_integral_leak_time=tau)
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=error, yaw_moment=0.0)
    a = math.exp(-DT / tau)
    for n in range(1, 401):
        out = shaped.shaped_yaw_rate_error(yaw, 20.0)
        integral = error * DT * (1.0 - a**n) / (1.0 - a)
        assert out == pytest.approx(error + k_i * integral, rel=1e-12)
    assert shaped.yaw_error_integral == pytest.approx(error * tau, rel=DT / tau)


def _ratio(**fis: float) -> VoltageIntegrator:
    return integrator(yaw_integral_reference_share=1.0, **fis)


def test_reference_ratio_integral_grows_as_s_does_in_a_steady_corner() -> None:
    # rho_n = n dt e G / (G^2 + eps^2), so k_I rho G = k_I n dt e G^2 / (G^2 + eps^2): S's ramp, scaled by the
    # reference's share of the floor
    k_i, error, reference, floor = 8.0, 0.004, 0.2, 0.05
    shaped = _ratio(yaw_integral_gain=k_i, yaw_integral_reference_floor=floor)
    yaw = YawControl(yaw_rate_reference=reference, yaw_rate_error=error, yaw_moment=0.0)
    share = reference**2 / (reference**2 + floor**2)
    for n in range(1, 101):
        value = shaped.shaped_yaw_rate_error(yaw, 20.0)
        assert value == pytest.approx(error * (1.0 + k_i * n * DT * share), rel=1e-12)


def test_reference_ratio_integral_changes_sign_with_the_reference_where_s_keeps_its_wind_up() -> None:
    k_i = 8.0
    ratio, plain = _ratio(yaw_integral_gain=k_i), integrator(yaw_integral_gain=k_i)
    left = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.004, yaw_moment=0.0)
    right = YawControl(yaw_rate_reference=-0.2, yaw_rate_error=0.0, yaw_moment=0.0)
    for _ in range(100):
        ratio.shaped_yaw_rate_error(left, 20.0)
        plain.shaped_yaw_rate_error(left, 20.0)
    wound = ratio.yaw_error_integral
    assert wound > 0.0
    ratio.shaped_yaw_rate_error(right, 20.0)
    plain.shaped_yaw_rate_error(right, 20.0)
    assert ratio.yaw_error_integral == pytest.approx(-wound, rel=1e-12)  # the same learnt ratio, opposite corner
    assert plain.yaw_error_integral > 0.0  # S still pushes the way of the last corner


def test_reference_ratio_integral_learns_nothing_on_a_straight_and_is_clipped_in_a_corner() -> None:
    k_i = 20.0
    shaped = _ratio(yaw_integral_gain=k_i)
    straight = YawControl(yaw_rate_reference=0.0, yaw_rate_error=0.01, yaw_moment=0.0)
    for _ in range(200):
        assert shaped.shaped_yaw_rate_error(straight, 20.0) == pytest.approx(0.01, rel=1e-12)
    assert shaped.yaw_integral_ratio == 0.0
    corner = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.3, yaw_moment=0.0)
    for _ in range(2000):
        shaped.shaped_yaw_rate_error(corner, 20.0)
    assert 0.0 < k_i * shaped.yaw_error_integral <= PAPER_FIS.yaw_rate_error_range + 1e-12
    shaped.shaped_yaw_rate_error(corner, 0.5 * DEFAULT.yaw_controller.min_speed)
    assert shaped.yaw_integral_ratio == 0.0 and shaped.yaw_error_integral == 0.0


def test_a_reference_share_blends_the_two_integral_terms() -> None:
    k_i, share = 8.0, 0.3
    blend, plain, ratio = integrator(yaw_integral_gain=k_i, yaw_integral_reference_share=share), \
        integrator(yaw_integral_gain=k_i), _ratio(yaw_integral_gain=k_i)
    for n in range(200):
        yaw = YawControl(yaw_rate_reference=0.2 * (1.0 if n < 120 else -1.0), yaw_rate_error=0.004, yaw_moment=0.0)
        for shaped in (blend, plain, ratio):
            shaped.shaped_yaw_rate_error(yaw, 20.0)
        expected = (1.0 - share) * plain.yaw_error_integral + share * ratio.yaw_error_integral
        assert blend.yaw_error_integral == pytest.approx(expected, rel=1e-12)

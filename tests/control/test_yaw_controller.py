"""Reference yaw model (eqs 24-25) and the yaw PI with N_t compensation (eqs 22-23) against the bicycle model."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from edtsc_common.config import read_values_file
from edtsc_common.signals import (
    DriverInput,
    ImuReading,
    LateralEstimate,
    TractionEstimate,
    WheelSpeeds,
    YawControl,
)
from edtsc_control.params import GRAVITY, ControlParams
from edtsc_control.yaw_controller import YawController

# the paper's yaw PI (Fig. 5a, full eq. 23 compensation, K_i = K_p^2 / (4 I)): the gains of
# config/presets/paper.yaml, which these tests check against theory; the defaults are tuned (config/control.yaml)
_DEFAULT = ControlParams.default()
_PAPER = read_values_file(Path(__file__).resolve().parents[2] / "config" / "presets" / "paper.yaml")
PARAMS = dataclasses.replace(_DEFAULT, yaw_controller=dataclasses.replace(_DEFAULT.yaw_controller, **{
    name: _PAPER[f"yaw_controller.{name}"] for name in ("proportional_gain", "integral_gain",
                                                         "lateral_moment_compensation")}))
VEH = PARAMS.vehicle
YAW = PARAMS.yaw_controller
L, LF, LR, R_WHEEL, INERTIA, MASS = (VEH.wheelbase, VEH.cg_to_front_axle, VEH.cg_to_rear_axle, VEH.wheel_radius,
                                     VEH.yaw_inertia, VEH.mass)
CF, CR = YAW.nominal_cornering_stiffness_front, YAW.nominal_cornering_stiffness_rear
DT = 0.005


def with_yaw(**changes: float) -> ControlParams:
    return dataclasses.replace(PARAMS, yaw_controller=dataclasses.replace(YAW, **changes))


def wheels_for(speed: float, yaw_rate: float) -> WheelSpeeds:
    # Front-axle centre speed of a car whose rear axle has no lateral velocity: sqrt(v^2 + (L gamma)^2).
    omega = math.hypot(speed, L * yaw_rate) / R_WHEEL
    return WheelSpeeds(omega, omega, omega, omega)


def traction_for(speed: float, *, valid: bool = True) -> TractionEstimate:
    return TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, vehicle_speed=speed, valid=valid)


def step(controller: YawController, *, speed: float, delta: float, gamma: float, beta: float = 0.0,
         cf: float = CF, cr: float = CR) -> YawControl:
    return controller.step(ImuReading(gamma, 0.0, 0.0), DriverInput(delta, 0.0, 0.0), wheels_for(speed, gamma),
                           LateralEstimate(beta, gamma, cf, cr, 0.0, 0.0), traction_for(speed))


def tyre_yaw_moment(*, beta: float, gamma: float, delta: float, speed: float) -> float:
    """Yaw moment of the lateral tyre forces of the linear bicycle model (ISO slip angles), = -N_t of eq. 22."""
    alpha_front = delta - beta - LF * gamma / speed
    alpha_rear = -beta + LR * gamma / speed
    return LF * 2.0 * CF * alpha_front - LR * 2.0 * CR * alpha_rear


def closed_loop_errors(params: ControlParams, *, steps: int, speed: float, delta: float, error0: float,
                       dt: float = DT) -> tuple[list[float], float]:
    """Yaw-rate errors of the controller on the eq. 22 yaw model (forward Euler, the tyre moment of the linear
    bicycle model with the controller's own stiffnesses, beta = 0)."""
    controller = YawController(params, dt=dt)
    gamma_des = step(YawController(params, dt=dt), speed=speed, delta=delta, gamma=0.0).yaw_rate_reference
    gamma = gamma_des + error0
    errors = []
    for _ in range(steps):
        out = step(controller, speed=speed, delta=delta, gamma=gamma)
        errors.append(out.yaw_rate_error)
        gamma += dt / INERTIA * (out.yaw_moment + tyre_yaw_moment(beta=0.0, gamma=gamma, delta=delta, speed=speed))
    return errors, gamma_des


def test_reference_is_the_linear_steady_state_with_the_estimated_stability_factor() -> None:
    k = MASS / (2.0 * L) * (LR / CF - LF / CR)  # eq. 25 by hand
    out = step(YawController(PARAMS), speed=20.0, delta=0.02, gamma=0.0)
    assert out.yaw_rate_reference == pytest.approx(20.0 * 0.02 / (L + k * 400.0), rel=1e-12)
    assert k > 0.0 and out.yaw_rate_reference < 20.0 * 0.02 / L  # understeer: below the kinematic yaw rate
    assert out.yaw_rate_error == pytest.approx(0.0 - out.yaw_rate_reference, rel=1e-12)  # eq. 45


def test_reference_follows_new_stiffness_estimates() -> None:
    cf, cr = 20000.0, 30000.0
    k = MASS / (2.0 * L) * (LR / cf - LF / cr)
    out = step(YawController(PARAMS), speed=15.0, delta=-0.03, gamma=0.0, cf=cf, cr=cr)
    assert out.yaw_rate_reference == pytest.approx(15.0 * -0.03 / (L + k * 225.0), rel=1e-12)


@pytest.mark.parametrize("delta", [0.3, -0.3])
def test_reference_is_bounded_by_the_friction_limit(delta: float) -> None:
    out = step(YawController(PARAMS), speed=25.0, delta=delta, gamma=0.0)
    assert out.yaw_rate_reference == pytest.approx(math.copysign(YAW.friction_coefficient * GRAVITY / 25.0, delta),
                                                   rel=1e-12)


def test_oversteer_estimate_is_bounded_by_the_critical_speed() -> None:
    out = step(YawController(PARAMS), speed=30.0, delta=0.01, gamma=0.0, cf=YAW.cornering_stiffness_max,
               cr=YAW.cornering_stiffness_min)
    v_crit = YAW.critical_speed_min
    assert out.yaw_rate_reference == pytest.approx(30.0 * 0.01 / (L * (1.0 - 30.0**2 / v_crit**2)), rel=1e-12)


def test_out_of_range_or_non_finite_estimates_fall_back() -> None:
    controller = YawController(PARAMS)
    step(controller, speed=20.0, delta=0.0, gamma=0.0, cf=1e9, cr=1.0)
    assert (controller.cornering_stiffness_front, controller.cornering_stiffness_rear) == (
        YAW.cornering_stiffness_max, YAW.cornering_stiffness_min)
    step(controller, speed=20.0, delta=0.0, gamma=0.0, cf=math.nan, cr=14000.0, beta=math.inf)
    assert controller.cornering_stiffness_front == YAW.cornering_stiffness_max  # last good kept (pair rejected)
    assert controller.body_slip_angle == 0.0


def test_compensation_equals_eq_23_from_the_tyre_forces() -> None:
    speed, delta, gamma, beta = 20.0, 0.03, 0.2, 0.01
    full = step(YawController(with_yaw(proportional_gain=0.0, integral_gain=0.0)), speed=speed, delta=delta,
                gamma=gamma, beta=beta)
    n_t = -tyre_yaw_moment(beta=beta, gamma=gamma, delta=delta, speed=speed)
    assert full.yaw_moment == pytest.approx(n_t, rel=1e-12)
    half = step(YawController(with_yaw(proportional_gain=0.0, integral_gain=0.0, lateral_moment_compensation=0.5)),
                speed=speed, delta=delta, gamma=gamma, beta=beta)
    assert half.yaw_moment == pytest.approx(0.5 * n_t, rel=1e-12)


def test_too_much_counter_clockwise_yaw_asks_for_a_clockwise_moment() -> None:
    params = with_yaw(integral_gain=0.0, lateral_moment_compensation=0.0)
    assert step(YawController(params), speed=20.0, delta=0.0, gamma=0.1).yaw_moment == pytest.approx(
        -YAW.proportional_gain * 0.1, rel=1e-12)
    assert step(YawController(params), speed=20.0, delta=0.0, gamma=-0.1).yaw_moment > 0.0


def test_p_control_step_response_is_the_first_order_closed_loop() -> None:
    # With full compensation eq. 22 is I de/dt = -K_p e: e(t) = e0 exp(-K_p t / I). Discretely (forward-Euler
    # plant) e_k = e0 (1 - a)^k, a = K_p dt / I, which differs from the continuous curve by at most
    # (-ln(1 - a) / a - 1) / e * e0 (max over k of x e^-x with x = k a).
    params = with_yaw(integral_gain=0.0)
    error0 = 0.1
    errors, _ = closed_loop_errors(params, steps=200, speed=20.0, delta=0.02, error0=error0)
    a = YAW.proportional_gain * DT / INERTIA
    discrete = error0 * (1.0 - a) ** np.arange(200)
    continuous = error0 * np.exp(-YAW.proportional_gain * DT * np.arange(200) / INERTIA)
    assert np.allclose(errors, discrete, rtol=1e-9, atol=1e-14)
    assert np.max(np.abs(np.array(errors) - continuous)) <= error0 * (-math.log(1.0 - a) / a - 1.0) / math.e


def test_pi_step_response_is_the_critically_damped_discrete_closed_loop() -> None:
    # x_k = (e_k, S_k-1): S_k = S_k-1 + e_k dt, u_k = -K_p e_k - K_i S_k, e_k+1 = e_k + dt u_k / I.
    kp, ki, error0, steps = YAW.proportional_gain, YAW.integral_gain, 0.1, 300
    assert ki == pytest.approx(kp**2 / (4.0 * INERTIA))  # the documented critically damped tuning
    errors, _ = closed_loop_errors(PARAMS, steps=steps, speed=20.0, delta=0.02, error0=error0)
    b = DT / INERTIA
    transition = np.array([[1.0 - b * kp - b * ki * DT, -b * ki], [DT, 1.0]])
    state, expected = np.array([error0, 0.0]), []
    for _ in range(steps):
        expected.append(state[0])
        state = transition @ state
    assert np.allclose(errors, expected, rtol=1e-9, atol=1e-13)


def test_pi_step_response_converges_to_the_continuous_one_at_first_order() -> None:
    # Continuous, zeta = 1, omega_n = K_p / (2 I): e(t) = e0 (1 - omega_n t) exp(-omega_n t). Halving dt must
    # halve the worst deviation (first-order discretisation): ratio within 2 +- 0.3.
    omega_n = YAW.proportional_gain / (2.0 * INERTIA)
    deviations = []
    for dt in (DT, DT / 2):
        steps = round(1.5 / dt)
        errors, _ = closed_loop_errors(PARAMS, steps=steps, speed=20.0, delta=0.02, error0=0.1, dt=dt)
        t = dt * np.arange(steps)
        deviations.append(np.max(np.abs(np.array(errors) - 0.1 * (1.0 - omega_n * t) * np.exp(-omega_n * t))))
    assert deviations[0] / deviations[1] == pytest.approx(2.0, abs=0.3)


def test_anti_windup_bounds_the_integral_and_recovers_fast() -> None:
    # A plant that does not respond (gamma held at 0.5 rad/s on a straight): the output saturates. Clamping stops
    # S where N_z = -K_p e - K_i S sits exactly on the limit: S* = (N_max - K_p e) / K_i.
    params = with_yaw(lateral_moment_compensation=0.0)
    kp, ki, n_max = YAW.proportional_gain, YAW.integral_gain, YAW.max_yaw_moment
    controller = YawController(params)
    for _ in range(400):
        out = step(controller, speed=20.0, delta=0.0, gamma=0.5)
    assert out.yaw_moment == pytest.approx(-n_max, rel=1e-12)
    frozen = (n_max - kp * 0.5) / ki
    assert controller.integral == pytest.approx(frozen, rel=1e-12)
    # error flips to -0.05 rad/s: off the limit at once; N_z > 0 once K_i S_k < K_p 0.05, S_k = S* - 0.05 k dt
    first = step(controller, speed=20.0, delta=0.0, gamma=-0.05)
    assert abs(first.yaw_moment) < n_max
    crossing = 1
    while step(controller, speed=20.0, delta=0.0, gamma=-0.05).yaw_moment <= 0.0:
        crossing += 1
    expected = math.ceil((frozen - kp * 0.05 / ki) / (0.05 * DT))
    assert abs(crossing - expected) <= 1
    naive = math.ceil((0.5 * 400 * DT - kp * 0.05 / ki) / (0.05 * DT))  # unclamped S = 1 rad: ~20 s
    assert crossing < naive / 10


def test_integral_never_stores_more_than_the_moment_limit() -> None:
    controller = YawController(with_yaw(lateral_moment_compensation=0.0, proportional_gain=0.0))
    for _ in range(2000):
        step(controller, speed=20.0, delta=0.0, gamma=0.8)
        assert YAW.integral_gain * abs(controller.integral) <= YAW.max_yaw_moment * (1.0 + 1e-12)


def test_low_speed_gives_no_moment_and_resets_the_integral() -> None:
    controller = YawController(PARAMS)
    step(controller, speed=20.0, delta=0.0, gamma=0.1)
    assert controller.integral != 0.0
    for speed in (1.0, 0.0, -1.0):
        out = step(controller, speed=speed, delta=0.1, gamma=0.1)
        assert out.yaw_moment == 0.0 and controller.integral == 0.0
        assert math.isfinite(out.yaw_rate_reference) and math.isfinite(out.yaw_rate_error)


@pytest.mark.parametrize("field", ["gamma", "delta", "speed"])
def test_non_finite_input_holds_the_last_output(field: str) -> None:
    """A non-finite gyro or steering input, or no finite speed at all (traction estimate and front wheels)."""
    controller = YawController(PARAMS)
    good = step(controller, speed=20.0, delta=0.02, gamma=0.1)
    for bad in (math.nan, math.inf, -math.inf):
        imu = ImuReading(bad if field == "gamma" else 0.1, 0.0, 0.0)
        driver = DriverInput(bad if field == "delta" else 0.02, 0.0, 0.0)
        wheels = WheelSpeeds(bad, 80.0, 80.0, 80.0) if field == "speed" else wheels_for(20.0, 0.1)
        traction = traction_for(bad if field == "speed" else 20.0)
        lateral = LateralEstimate(0.0, 0.1, CF, CR, 0.0, 0.0)
        assert controller.step(imu, driver, wheels, lateral, traction) is good
    assert controller.rejected_inputs == 3


def test_speed_is_the_traction_estimates_and_the_front_wheels_stand_in_for_an_unusable_one() -> None:
    """Eq. 24 with the traction estimate's v (the wheels read another speed; speed_source traction_estimate);
    with that estimate invalid or non-finite, with the front wheels' v (their kinematics: the front-axle centre at
    sqrt(v^2 + (L gamma)^2))."""
    controller = YawController(PARAMS)
    delta, gamma = 0.03, 0.2
    lateral = LateralEstimate(0.0, gamma, CF, CR, 0.0, 0.0)
    driver, imu = DriverInput(delta, 0.0, 0.0), ImuReading(gamma, 0.0, 0.0)
    k = MASS / (2.0 * L) * (LR / CF - LF / CR)
    expected = {v: v * delta / (L + k * v * v) for v in (15.0, 12.0)}
    wheels = wheels_for(12.0, gamma)
    out = controller.step(imu, driver, wheels, lateral, traction_for(15.0))
    assert out.yaw_rate_reference == pytest.approx(expected[15.0], rel=1e-12)
    for traction in (traction_for(15.0, valid=False), traction_for(math.nan)):
        out = controller.step(imu, driver, wheels, lateral, traction)
        assert out.yaw_rate_reference == pytest.approx(expected[12.0], rel=1e-9)
    # speed_source front_wheels (the paper preset): the wheels' v, the traction estimate's while they are unusable
    wheel_first = YawController(with_yaw(speed_source="front_wheels"))
    out = wheel_first.step(imu, driver, wheels, lateral, traction_for(15.0))
    assert out.yaw_rate_reference == pytest.approx(expected[12.0], rel=1e-9)
    out = wheel_first.step(imu, driver, WheelSpeeds(math.nan, 80.0, 80.0, 80.0), lateral, traction_for(15.0))
    assert out.yaw_rate_reference == pytest.approx(expected[15.0], rel=1e-12)
    assert controller.rejected_inputs == wheel_first.rejected_inputs == 0


def test_same_inputs_give_bit_identical_outputs() -> None:
    a, b = YawController(PARAMS), YawController(PARAMS)
    for k in range(50):
        gamma = 0.3 * math.sin(0.1 * k)
        assert step(a, speed=25.0, delta=0.05, gamma=gamma, beta=0.01) == step(b, speed=25.0, delta=0.05,
                                                                                 gamma=gamma, beta=0.01)


@pytest.mark.parametrize("offset", [0.002, -0.01])
def test_the_learnt_gyro_offset_is_taken_off_the_measured_yaw_rate(offset):
    # a gyro reading true + b with the lateral estimator's offset b: the error of the unbiased gyro, exactly
    speed, delta, gamma = 20.0, 0.02, 0.1
    biased = ImuReading(gamma + offset, 0.0, 0.0)
    lateral = LateralEstimate(0.0, gamma, CF, CR, 0.0, 0.0, yaw_rate_offset=offset)
    args = (DriverInput(delta, 0.0, 0.0), wheels_for(speed, gamma), lateral, traction_for(speed))
    compensated = YawController(with_yaw(yaw_rate_source="offset_compensated"), dt=DT).step(biased, *args)
    unbiased = step(YawController(PARAMS, dt=DT), speed=speed, delta=delta, gamma=gamma)
    assert compensated.yaw_rate_error == pytest.approx(unbiased.yaw_rate_error, abs=1e-15)
    raw = YawController(with_yaw(yaw_rate_source="imu"), dt=DT).step(biased, *args)
    assert raw.yaw_rate_error - unbiased.yaw_rate_error == pytest.approx(offset, abs=1e-12)


def test_a_non_finite_gyro_offset_is_not_applied():
    speed, delta, gamma = 20.0, 0.02, 0.1
    lateral = LateralEstimate(0.0, gamma, CF, CR, 0.0, 0.0, yaw_rate_offset=math.nan)
    out = YawController(PARAMS, dt=DT).step(ImuReading(gamma, 0.0, 0.0), DriverInput(delta, 0.0, 0.0),
                                            wheels_for(speed, gamma), lateral, traction_for(speed))
    assert out.yaw_rate_error == step(YawController(PARAMS, dt=DT), speed=speed, delta=delta,
                                      gamma=gamma).yaw_rate_error


BLEND = with_yaw(yaw_rate_source="observer_blend", observer_blend_weight=0.7,
                 observer_blend_lateral_acceleration_start=4.0, observer_blend_lateral_acceleration_end=7.0)


@pytest.mark.parametrize(("ay", "weight"), [(0.0, 0.7), (-3.9, 0.7), (5.5, 0.35), (-5.5, 0.35), (7.0, 0.0),
                                            (9.0, 0.0)])
def test_the_observer_blend_weights_the_observers_yaw_rate_by_the_lateral_acceleration(ay, weight):
    # gamma = gamma_c + w (gamma^ - gamma_c), w = w_0 clamp((a_end - |a_y|) / (a_end - a_start), 0, 1):
    # w_0 in the linear range, linear to 0 at a_end, the offset-compensated gyro alone beyond
    gyro, offset, observer = 0.112, 0.002, 0.1
    lateral = LateralEstimate(0.0, observer, CF, CR, 0.0, 0.0, yaw_rate_offset=offset)
    gamma = YawController(BLEND, dt=DT).measured_yaw_rate(ImuReading(gyro, 0.0, ay), lateral)
    compensated = gyro - offset
    assert gamma == pytest.approx(compensated + weight * (observer - compensated), abs=1e-15)


@pytest.mark.parametrize("lateral", [
    LateralEstimate(0.0, 0.1, CF, CR, 0.0, 0.0, valid=False),  # held by the estimator: stale
    LateralEstimate(0.0, math.nan, CF, CR, 0.0, 0.0),
])
def test_the_observer_blend_falls_back_to_the_compensated_gyro_on_an_unusable_estimate(lateral):
    controller = YawController(BLEND, dt=DT)
    assert controller.measured_yaw_rate(ImuReading(0.12, 0.0, 1.0), lateral) == 0.12
    usable = LateralEstimate(0.0, 0.1, CF, CR, 0.0, 0.0)
    assert controller.measured_yaw_rate(ImuReading(0.12, 0.0, math.nan), usable) == 0.12  # no a_y: no weight


def test_the_observer_blend_needs_its_acceleration_window_in_order():
    from edtsc_common.config import load_config
    from edtsc_common.errors import ParameterError

    values = {key: item.value for key, item in load_config().items()}
    values["yaw_controller.observer_blend_lateral_acceleration_end"] = 3.0
    with pytest.raises(ParameterError, match=r"yaw_controller\.observer_blend_lateral_acceleration_end"):
        ControlParams.from_values(values)

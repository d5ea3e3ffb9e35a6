"""The front-axle speed reference (edtsc_estimators/front_axle.py) and its use by the torque observer."""

from __future__ import annotations

import dataclasses
import math

import pytest

from edtsc_common.signals import DriverInput, ImuReading, LateralEstimate, MotorFeedback, WheelSpeeds
from edtsc_estimators.front_axle import FrontAxleSpeed
from edtsc_estimators.torque_observer import TorqueObserver
from edtsc_plant.tyre import combined_slip_forces, peak_argument

R, LF, L, TRACK = 0.23, 0.83, 1.53, 1.2
FZ = 0.5 * 260.0 * 9.80665 * (L - LF) / L  # [N] static front wheel load, 583.3 N
ROLLING = 0.015
KAPPA_PEAK, CX, EX, ALPHA_PEAK = 0.12, 1.65, 0.1, 0.15  # config/tyre.yaml, front tyre


def make_front_axle() -> FrontAxleSpeed:
    return FrontAxleSpeed(
        wheel_radius=R, cg_to_front_axle=LF, wheelbase=L, rolling_resistance_coefficient=ROLLING,
        wheel_inertia=0.23, wheel_load=FZ, lateral_peak_slip_angle=ALPHA_PEAK, longitudinal_peak_slip=KAPPA_PEAK,
        longitudinal_shape=CX, longitudinal_curvature=EX,
    )


def front_wheel_speeds(front_axle: FrontAxleSpeed, *, vx: float, vy: float, yaw_rate: float, steering: float,
                       ax: float = 0.0, friction: float = 1.0) -> tuple[float, float]:
    """The two front wheels' rolling speeds [rad/s] built forward from the body motion (the module docstring's
    geometry), each with the slip its tyre needs at the true slip angle."""
    axle_lateral = vy + LF * yaw_rate
    tan_alpha = math.tan(steering - math.atan2(axle_lateral, vx))
    kappa = front_axle.slip(tan_alpha=tan_alpha, longitudinal_acceleration=ax, friction=friction)
    heading = [(vx + side * yaw_rate * TRACK / 2) * math.cos(steering) + axle_lateral * math.sin(steering)
               for side in (-1.0, 1.0)]
    return tuple((1.0 + kappa) * h / R for h in heading)


@pytest.mark.parametrize(("vx", "vy", "yaw_rate", "steering"), [
    (8.0, -0.15, 0.9, 0.25),  # skidpad-like, the rear sliding out
    (27.8, 0.05, 0.3, 0.03),  # 100 km/h lane change
    (3.0, 0.02, -0.6, -0.4),  # a slow right hairpin
    (15.0, 0.0, 0.0, 0.0),  # straight
])
def test_inverting_the_front_axle_geometry_is_exact_given_the_body_slip(vx, vy, yaw_rate, steering):
    front_axle = make_front_axle()
    left, right = front_wheel_speeds(front_axle, vx=vx, vy=vy, yaw_rate=yaw_rate, steering=steering, ax=1.5)
    v = front_axle.speed(front_left=left, front_right=right, steering_angle=steering, yaw_rate=yaw_rate,
                         longitudinal_acceleration=1.5, speed_estimate=vx, tan_body_slip=vy / vx, friction=1.0)
    assert v == pytest.approx(vx, rel=1e-12)


def test_without_the_body_slip_the_rear_axle_is_taken_to_roll_without_lateral_slip():
    """v_y = l_r gamma (no rear slip angle) is what the fallback assumes: exact then, and off by the rear axle's
    lateral velocity times tan(delta) when the rear slides."""
    front_axle = make_front_axle()
    vx, yaw_rate, steering = 10.0, 0.5, 0.12
    for rear_lateral, expected_error in ((0.0, 0.0), (-0.3, -0.3 * math.tan(steering))):
        vy = (L - LF) * yaw_rate + rear_lateral
        left, right = front_wheel_speeds(front_axle, vx=vx, vy=vy, yaw_rate=yaw_rate, steering=steering)
        v = front_axle.speed(front_left=left, front_right=right, steering_angle=steering, yaw_rate=yaw_rate,
                             longitudinal_acceleration=0.0, speed_estimate=vx, tan_body_slip=None, friction=1.0)
        # the geometry's error is exactly rear_lateral tan(delta); the front slip, then read at the kinematic slip
        # angle (0.03 rad off the true one), moves it by a further 2e-4 of v_x
        assert v - vx == pytest.approx(expected_error, abs=3e-4 * vx if rear_lateral else 1e-12)


def test_straight_running_slope_is_the_hand_computed_bx_cx():
    """B_x = u* / kappa*, u* the MF peak argument for C_x = 1.65, E_x = 0.1: B_x C_x = 19.976 /unit slip, so a
    free-rolling front tyre on a dry straight slips by -f_r / (B_x C_x) = -7.51e-4."""
    front_axle = make_front_axle()
    bx_cx = peak_argument(CX, EX) / KAPPA_PEAK * CX
    assert bx_cx == pytest.approx(19.976, abs=1e-3)
    assert front_axle.slope(0.0) == bx_cx
    assert front_axle.slip(tan_alpha=0.0, longitudinal_acceleration=0.0, friction=1.0) == pytest.approx(
        -ROLLING / bx_cx, rel=1e-12)


@pytest.mark.parametrize("friction", [1.0, 0.5])
@pytest.mark.parametrize("slip_angle", [0.0, 0.02, 0.08, 0.14])
@pytest.mark.parametrize("ax", [0.0, 3.0])
def test_front_slip_gives_the_plant_tyre_the_force_a_free_rolling_wheel_needs(friction, slip_angle, ax):
    """Against the plant's combined-slip Magic Formula (edtsc_plant/tyre.py, an independent implementation): at
    the estimated kappa_f the tyre's Fx is -f_r Fz - J_w a_x / r to 1 % (the small-slip limit s_x << s_y of the
    module docstring; at 0.14 rad the front is at 95 % of its grip)."""
    front_axle = make_front_axle()
    tan_alpha = math.tan(slip_angle)
    kappa = front_axle.slip(tan_alpha=tan_alpha, longitudinal_acceleration=ax, friction=friction)
    bx = peak_argument(CX, EX) / KAPPA_PEAK
    by = peak_argument(1.35, 0.1) / math.tan(ALPHA_PEAK)
    fx, _ = combined_slip_forces(kappa, tan_alpha, friction * FZ, bx, CX, EX, KAPPA_PEAK, by, 1.35, 0.1,
                                 math.tan(ALPHA_PEAK))
    needed = -ROLLING * FZ - 0.23 * ax / R**2  # J_w (dw/dt) / r with dw/dt = a_x / r
    assert fx == pytest.approx(needed, rel=0.01)


# --- the torque observer with and without the lateral estimate ------------------------------------------------
KT, KF, FC, G = 0.5, 0.01, 0.15, 0.25


def _steady_turn_inputs(torque_params, *, vx: float, vy: float, yaw_rate: float, steering: float):
    """Sensor values of a steady turn; the motor current balances the estimator's own driving resistance, so its
    eq. 16 predicts a constant speed and the fused speed settles on the front-axle reference alone."""
    front_axle = make_front_axle()
    left, right = front_wheel_speeds(front_axle, vx=vx, vy=vy, yaw_rate=yaw_rate, steering=steering)
    p = torque_params
    resistance = 0.5 * p.air_density * p.drag_area * vx * vx + p.rolling_resistance_coefficient * p.vehicle_mass * (
        p.gravity * math.tanh(vx / p.resistance_speed_band))
    wm = vx / (G * R)
    current = (KF * wm + FC * math.tanh(wm / 2.0) + 0.5 * resistance * G * R) / KT
    return (MotorFeedback(current, current, wm, wm), WheelSpeeds(left, right, 0.0, 0.0), ImuReading(yaw_rate, 0.0, 0.0),
            DriverInput(steering, 0.5, 0.0))


def _settled_speed(observer: TorqueObserver, inputs, lateral) -> float:
    for _ in range(600):  # 3 s: the 10 rad/s observer settles to < 1e-9
        estimate = observer.step(*inputs, lateral)
    return estimate.vehicle_speed


def test_the_lateral_estimate_removes_the_cornering_bias_of_the_speed(torque_params):
    """Skidpad-like turn, the rear axle sliding out at 0.3 m/s: given the body slip, the fused speed is exact; the
    no-rear-slip fallback reads 0.3 tan(delta) low (0.077 m/s, a slip-ratio bias of 0.01 at 8 m/s), give or take
    the front slip it then reads at a 0.04 rad wrong slip angle (4e-4 of v_x)."""
    vx, vy, yaw_rate, steering = 8.0, (L - LF) * 0.9 - 0.3, 0.9, 0.25
    inputs = _steady_turn_inputs(torque_params, vx=vx, vy=vy, yaw_rate=yaw_rate, steering=steering)
    lateral = LateralEstimate(math.atan2(vy, vx), yaw_rate, 20000.0, 20000.0, 1.0, 1.0, road_friction=1.0)
    with_beta = _settled_speed(TorqueObserver(torque_params), inputs, lateral)
    without = _settled_speed(TorqueObserver(torque_params), inputs, None)
    assert with_beta == pytest.approx(vx, abs=1e-6)
    assert without - vx == pytest.approx(-0.3 * math.tan(steering), abs=4e-4 * vx)


@pytest.mark.parametrize("change", [
    {"valid": False}, {"body_slip_angle": math.nan}, {"road_friction": math.inf}, {"road_friction": -0.2},
])
def test_an_unusable_lateral_estimate_is_the_same_as_none(torque_params, change):
    inputs = _steady_turn_inputs(torque_params, vx=8.0, vy=0.0, yaw_rate=0.9, steering=0.25)
    bad = dataclasses.replace(LateralEstimate(-0.02, 0.9, 20000.0, 20000.0, 1.0, 1.0, road_friction=0.6), **change)
    a, b = TorqueObserver(torque_params), TorqueObserver(torque_params)
    for _ in range(50):
        estimate = a.step(*inputs, bad)
        assert estimate.valid  # the traction estimate does not depend on the lateral one being good
        assert estimate == b.step(*inputs, None)


def test_lateral_input_false_ignores_the_lateral_estimate(torque_params):
    inputs = _steady_turn_inputs(torque_params, vx=8.0, vy=0.0, yaw_rate=0.9, steering=0.25)
    lateral = LateralEstimate(-0.02, 0.9, 20000.0, 20000.0, 1.0, 1.0, road_friction=0.6)
    off = TorqueObserver(dataclasses.replace(torque_params, lateral_input=False))
    reference = TorqueObserver(torque_params)
    for _ in range(50):
        assert off.step(*inputs, lateral) == reference.step(*inputs, None)


def test_the_wheel_speeds_answer_to_the_previous_steering_command(torque_params):
    """steering_delay_steps = 1: a new command changes the speed estimate one step later, not at once."""
    inputs = _steady_turn_inputs(torque_params, vx=8.0, vy=0.0, yaw_rate=0.9, steering=0.25)
    steered = (*inputs[:3], DriverInput(0.05, 0.5, 0.0))
    a, b = TorqueObserver(torque_params), TorqueObserver(torque_params)
    for _ in range(20):
        a.step(*inputs)
        b.step(*inputs)
    assert a.step(*steered) == b.step(*inputs)  # the command of this step is not behind this step's wheels
    assert a.step(*inputs).vehicle_speed != b.step(*inputs).vehicle_speed  # it is behind the next step's

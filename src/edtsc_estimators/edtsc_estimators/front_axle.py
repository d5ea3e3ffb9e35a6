"""Longitudinal body speed v_x from the two free-rolling front wheels, through the front axle's geometry and the
front tyres' longitudinal slip (beyond the paper: the speed reference of the slip-ratio estimate, slip_estimator.py).

Why: eq. 19 needs the body speed V to 0.1 % (a 0.001 slip error is 0.008 m/s at 8 m/s). The mean front-wheel
speed r (w_FL + w_FR) / 2 reads V only on a straight. In a turn it reads the front-axle centre's speed along the
wheels' heading, minus the tyres' own longitudinal slip; on the skidpad (0.75 g, 8 m/s) that is 0.075 m/s below
v_x, a +0.009 slip bias that switches on and off with the cornering (measured against the plant's ground truth).

Geometry (REP 103; delta the road-wheel angle, both front wheels steered alike; t the track width):
    velocity of the front-axle centre in the body frame:  (v_x, v_y + l_f gamma),  v_y = v_x tan(beta)
    along the heading of wheel FL/FR:  (v_x -/+ gamma t / 2) cos(delta) + (v_y + l_f gamma) sin(delta)
    mean of the two:                   V_h = v_x cos(delta) + (v_y + l_f gamma) sin(delta)
    rolling speed of a wheel:          r w = (1 + kappa_f) V_h      (ISO slip, kappa_f < 0 on a free-rolling wheel)
so, with the mean rolling speed V_f = r (w_FL + w_FR) / 2 and the two wheels' slip kappa_f taken alike,
    v_x = (V_f / (1 + kappa_f) - l_f gamma sin(delta)) / (cos(delta) + tan(beta) sin(delta))
This is exact for any front slip angle: the slip angle is what makes the axle's lateral velocity v_y + l_f gamma
differ from its kinematic value, and beta carries it. beta comes from the lateral estimator (its estimate of the
previous control step, 5 ms old); without it the rear axle is taken to roll without lateral slip, v_y - l_r gamma
= 0, i.e. v_y + l_f gamma = L gamma: v_x = (V_f / (1 + kappa_f) - L gamma sin(delta)) / cos(delta).

Front tyre longitudinal slip. A free-rolling wheel is driven by its tyre against the rolling-resistance moment
f_r Fz r and its own spin-up inertia, so the tyre carries Fx = -f_r Fz - J_w (dw/dt) / r, with dw/dt ~ a_x / r
(the wheel follows the body's longitudinal acceleration). That force needs a slip kappa_f. Small longitudinal slip
under a lateral slip tan(alpha_f): with the normalised combined-slip Magic Formula of the tyre data (the plant's
tyre.py model; s_x = kappa / kappa*, s_y = tan(alpha) / tan(alpha*), rho = sqrt(s_x^2 + s_y^2)),
    Fx = mu Fz f_x(rho kappa*) s_x / rho  ->  Fx = mu Fz [f_x(|s_y| kappa*) / (|s_y| kappa*)] kappa   (s_x << s_y)
so kappa_f = Fx / (mu Fz S(s_y)), S the secant slope of the longitudinal curve at the lateral slip level (B_x C_x
on a straight). A turn lowers S (0.7 of B_x C_x at 0.08 rad on the front, mu_jump), a wet road lowers mu: on
mu_jump kappa_f goes from -0.0008 (dry) to -0.0021 (wet), 0.01 m/s at 8 m/s. mu comes from the lateral
estimator's road-friction EKF (previous step), 1 (the tyre data's dry road) without it. The load Fz in the
inertia term is the front wheel's static load (downforce and load transfer left out: they change a 0.001-level
correction by at most a third at 100 km/h, where the lane changes hardly accelerate).

Measured (open loop, seed 1, against the ground truth; slip r / RMS of the worse rear wheel, with the speed
observer at 10 rad/s): skidpad 0.705 / 0.0085 -> 0.994 / 0.0007, mu_jump 0.900 / 0.0050 -> 0.994 / 0.0006,
sine_dwell 0.978 -> 0.998, track 0.992 / 0.0058 -> 0.999 / 0.0021; the tyre-slip term alone is worth
0.988 -> 0.994 on mu_jump.
"""

from __future__ import annotations

import math

from edtsc_estimators.friction import magic_formula_peak_argument

_MIN_LATERAL_SLIP = 1e-6  # normalised lateral slip below which the straight-running limit B_x C_x is exact enough
_MIN_SPEED = 1.0  # [m/s] floor of v_x in the front slip angle's l_f gamma / v_x (a launch from rest)


class FrontAxleSpeed:
    """v_x [m/s] from the front wheels (module docstring). Parameters: wheel radius r [m], l_f [m], L [m],
    rolling-resistance coefficient f_r [-], the front wheel's inertia J_w [kg m^2] and static load Fz [N], and the
    front tyre's nominal shape: lateral peak slip angle alpha* [rad], longitudinal peak slip kappa* [-], shape C_x
    [-] and curvature E_x [-] of the longitudinal Magic Formula. Stateless: ``slip`` and ``speed`` are pure."""

    __slots__ = ("_bx", "_cx", "_ex", "_inertia_term", "_inv_peak_tan", "_peak_kappa", "_rolling", "_straight_slope",
                 "cg_to_front_axle", "wheel_radius", "wheelbase")

    def __init__(
        self,
        *,
        wheel_radius: float,
        cg_to_front_axle: float,
        wheelbase: float,
        rolling_resistance_coefficient: float,
        wheel_inertia: float,
        wheel_load: float,
        lateral_peak_slip_angle: float,
        longitudinal_peak_slip: float,
        longitudinal_shape: float,
        longitudinal_curvature: float,
    ):
        self.wheel_radius = wheel_radius
        self.cg_to_front_axle = cg_to_front_axle
        self.wheelbase = wheelbase
        self._rolling = rolling_resistance_coefficient
        self._inertia_term = wheel_inertia / (wheel_radius * wheel_radius * wheel_load)  # J_w / (r^2 Fz) [s^2/m]
        self._inv_peak_tan = 1.0 / math.tan(lateral_peak_slip_angle)
        self._peak_kappa = longitudinal_peak_slip
        self._bx = magic_formula_peak_argument(longitudinal_shape, longitudinal_curvature) / longitudinal_peak_slip
        self._cx = longitudinal_shape
        self._ex = longitudinal_curvature
        self._straight_slope = self._bx * self._cx  # B_x C_x: dFx/dkappa at 0 per unit of mu Fz

    def slope(self, tan_alpha: float) -> float:
        """S(s_y) = f_x(|s_y| kappa*) / (|s_y| kappa*) [-]: the longitudinal secant slope per unit of mu Fz at the
        lateral slip tan(alpha) [-] (B_x C_x at tan(alpha) = 0)."""
        level = abs(tan_alpha) * self._inv_peak_tan
        if level < _MIN_LATERAL_SLIP:
            return self._straight_slope
        x = level * self._peak_kappa
        bx = self._bx * x
        return math.sin(self._cx * math.atan(bx - self._ex * (bx - math.atan(bx)))) / x

    def slip(self, *, tan_alpha: float, longitudinal_acceleration: float, friction: float) -> float:
        """kappa_f [-] of a free-rolling front tyre: Fx / Fz = -f_r - J_w a_x / (r^2 Fz), over mu S(s_y)."""
        force_per_load = -self._rolling - self._inertia_term * longitudinal_acceleration
        return force_per_load / (friction * self.slope(tan_alpha))

    def speed(
        self,
        *,
        front_left: float,
        front_right: float,
        steering_angle: float,
        yaw_rate: float,
        longitudinal_acceleration: float,
        speed_estimate: float,
        tan_body_slip: float | None,
        friction: float,
    ) -> float:
        """v_x [m/s] from the front wheel speeds [rad/s], the road-wheel angle delta [rad] behind them, the yaw rate
        [rad/s], the longitudinal acceleration [m/s^2], a current estimate of v_x [m/s] (for the front slip angle
        only), tan(beta) [-] (None: the no-rear-slip kinematics) and the road friction mu [-]."""
        sin_d = math.sin(steering_angle)
        cos_d = math.cos(steering_angle)
        v = speed_estimate if speed_estimate > _MIN_SPEED else _MIN_SPEED
        # v_y + l_f gamma = lever gamma + slope v_x
        if tan_body_slip is None:  # the rear axle rolls without lateral slip: v_y + l_f gamma = L gamma
            lever, slope = self.wheelbase, 0.0
        else:
            lever, slope = self.cg_to_front_axle, tan_body_slip
        axle_lateral = lever * yaw_rate + slope * v
        # the tyre's lateral slip tan(alpha_f) = tan(delta - atan((v_y + l_f gamma) / v_x)), by the angle-difference
        # identity (no atan / tan calls on the 5 ms path)
        ratio = axle_lateral / v
        tan_alpha = (sin_d - ratio * cos_d) / (cos_d + ratio * sin_d)
        kappa = self.slip(tan_alpha=tan_alpha, longitudinal_acceleration=longitudinal_acceleration, friction=friction)
        heading_speed = 0.5 * self.wheel_radius * (front_left + front_right) / (1.0 + kappa)  # V_h
        return (heading_speed - lever * yaw_rate * sin_d) / (cos_d + slope * sin_d)

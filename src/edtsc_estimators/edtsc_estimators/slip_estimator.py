"""Slip-ratio estimation from the reaction torque (paper eqs 16-20), with the vehicle-speed state fused toward the
free-rolling front wheels.

Longitudinal model, eq. 16:  M_eq dV/dt = F_d - F_dr, with
    F_d  = sum_i T_R,i / (G r)        the drive force of the two rear tyres from the observed reaction torques
                                      (project gear convention: T_R = G r F_x at the motor shaft, omega_w = G omega_m)
    F_dr = 1/2 rho C_d A V |V| + f_r M g tanh(V / v_band)     aero drag + rolling resistance (nominal values)
    M_eq = M + 2 J_w,front / r^2      the two free-rolling front wheels are spun up by their tyre force, which
                                      the body feels as 2 J_w / r^2 = 8.7 kg of extra mass (3.3 % of M); the rear
                                      wheels' inertia is already inside the motor inertia J_n of the observer.
Slip ratio, eq. 19:  lambda = (V_w - V) / V_w, V_w = r omega = r G omega_m.

Paper erratum, eq. 20. Differentiating eq. 19 (lambda = 1 - V/V_w):
    dlambda/dt = -V'/V_w + V V_w'/V_w^2 = -V'/V_w + (1 - lambda) omega_m'/omega_m
and substituting eq. 16 with F_d = sum T_R / (G r), V_w = r G omega_m:
    dlambda/dt = -(omega_m'/omega_m) lambda + omega_m'/omega_m - sum_i T_R,i / (r^2 G^2 M omega_m)
                 + F_dr / (r G M omega_m)                                              (eq. 20, corrected)
The printed eq. 20 has +(omega_m'/omega_m) lambda (sign), G instead of G^2 on the T_R term (it also writes the
drive-force relation as "F_dr = T_R / r", dropping the gear and naming the resistance), and one wheel's T_R over
the whole M. With two driven wheels, each T_R,i accelerates the whole car together with the other: the exact form
uses the sum of both reaction torques over the total mass (a "per-wheel share" M/2 per wheel is equivalent only
while both torques are equal, i.e. not during split-mu or torque vectoring). :func:`slip_ratio_rate` implements
the corrected form and the tests check it against the derivative of eq. 19.

What is implemented, and why: the speed V is integrated once from eq. 16 and each wheel's lambda follows from
eq. 19 algebraically. That is the exact solution of the corrected eq. 20 from a consistent initial value, without
its drawbacks: eq. 20 needs omega_m' (a differentiated, noisy signal), is singular at omega_m = 0, and would
integrate two slip states that must stay consistent with one body speed. The T_R that drives eq. 16 is eq. 11's,
in momentum form (torque_observer.py): the integral of -J_n domega_m/dt is -J_n (omega_m,k - omega_m,k-1), so the
integration needs neither the derivative nor the Q-filter, whose lag would otherwise accumulate into the speed.

Beyond the paper, because the integral drifts with model error (F_dr, mass, the drag of the front tyres' lateral
force in a turn): the speed state is corrected toward the front wheels by a two-state Luenberger observer
(:class:`VehicleSpeedObserver`) that also learns a constant acceleration bias, so during a gap in the front-wheel
measurement (gated off) the model error learnt before the gap stays compensated. Each rear wheel's ground speed
is V -/+ gamma t / 2 (left/right), which the paper's single V omits: without it a 0.5 rad/s turn at 10 m/s would
read 0.03 of spurious slip at each rear wheel.
"""

from __future__ import annotations

import math


def driving_resistance(
    speed: float,
    *,
    air_density: float,
    drag_area: float,
    rolling_resistance_coefficient: float,
    mass: float,
    gravity: float,
    speed_band: float,
) -> float:
    """F_dr [N] at body speed V [m/s]: 1/2 rho C_d A V |V| + f_r M g tanh(V / v_band), opposing the motion.

    tanh regularises sign(V): the rolling resistance fades in below v_band instead of jumping at standstill,
    where it is really a static force of unknown value. The rolling resistance of all four tyres is counted
    (f_r times the static weight; the front tyres' share reaches the body as their Fx = -f_r Fz, the rear tyres'
    as a moment the reaction-torque observer also sees). Downforce adds f_r F_down (14 N at 100 km/h with the
    plant's aero), which is left to the speed observer's bias state.
    """
    return resistance_from_coefficients(
        speed,
        aero=0.5 * air_density * drag_area,
        rolling=rolling_resistance_coefficient * mass * gravity,
        speed_band=speed_band,
    )


def resistance_from_coefficients(speed: float, *, aero: float, rolling: float, speed_band: float) -> float:
    """F_dr [N] = aero V |V| + rolling tanh(V / v_band); aero = 1/2 rho C_d A [kg/m], rolling = f_r M g [N]."""
    return aero * speed * abs(speed) + rolling * math.tanh(speed / speed_band)


def slip_ratio(wheel_speed: float, ground_speed: float, *, floor: float) -> float:
    """lambda [-] of eq. 19 from the wheel's circumferential speed V_w = r omega [m/s] and its ground speed V [m/s].

    Traction (V_w >= V >= 0): exactly (V_w - V)/V_w. When the wheel is slower than the ground (braking or
    coasting drag) the denominator becomes the larger of the two, |V|, so lambda stays in [-1, 1]; this is the
    plant's ground-truth convention (V_w - V)/max(V_w, V). ``floor`` [m/s] bounds the denominator near standstill,
    where both speeds vanish and eq. 19 is undefined.
    """
    denominator = abs(wheel_speed)
    if abs(ground_speed) > denominator:
        denominator = abs(ground_speed)
    if denominator < floor:
        denominator = floor
    return (wheel_speed - ground_speed) / denominator


def slip_ratio_rate(
    *,
    slip: float,
    motor_speed: float,
    motor_acceleration: float,
    total_reaction_torque: float,
    driving_resistance: float,
    mass: float,
    wheel_radius: float,
    gear_ratio: float,
) -> float:
    """dlambda/dt [1/s] by the corrected eq. 20 (module docstring), for one driven wheel on a straight.

    slip [-], motor_speed omega_m [rad/s] (non-zero), motor_acceleration [rad/s^2], total_reaction_torque = the
    sum of both rear motors' T_R [N m], driving_resistance F_dr [N], mass [kg], wheel_radius r [m], gear_ratio G.
    """
    ratio = motor_acceleration / motor_speed
    return (
        -ratio * slip
        + ratio
        - total_reaction_torque / (wheel_radius * wheel_radius * gear_ratio * gear_ratio * mass * motor_speed)
        + driving_resistance / (wheel_radius * gear_ratio * mass * motor_speed)
    )


class VehicleSpeedObserver:
    """Body speed from eq. 16 corrected toward a measured speed: discrete Luenberger observer, FilterPy style.

    State x = [V, b]:
        x[0] = V [m/s]    longitudinal body speed
        x[1] = b [m/s^2]  acceleration bias of the force model (model minus truth), assumed constant
    Continuous model dV/dt = a_model - b, db/dt = 0; measurement z = V (free-rolling front wheels).
    ``predict(a_model)`` integrates a_model by the trapezoidal rule over dt (a_model is a sample of a continuous
    signal) and subtracts dt b. ``update(z)`` applies the gain K = [k1, k2]:  V += k1 e, b += k2 e, e = z - V.
    Gain, placed in closed form: the error dynamics are e+ = (I - K H) F e with F = [[1, -dt], [0, 1]],
    H = [1, 0], whose characteristic polynomial is z^2 - (2 - k1 + k2 dt) z + (1 - k1). A double pole at
    p = exp(-omega_v dt) (critically damped, bandwidth omega_v) gives k1 = 1 - p^2 and k2 = -(1 - p)^2 / dt.
    Without ``update`` calls (gate closed) the state runs open loop on the model with the last learnt bias.
    """

    __slots__ = ("_a_prev", "_bandwidth", "_dt", "_k1", "_k2", "bias", "initialised", "speed")

    def __init__(self, *, bandwidth: float, dt: float):
        self._bandwidth = bandwidth
        self._place(dt)
        self.speed = 0.0
        self.bias = 0.0
        self._a_prev = 0.0
        self.initialised = False

    def _place(self, dt: float) -> None:
        """F over dt [s] and the gain of the double pole exp(-omega_v dt) (class docstring)."""
        p = math.exp(-self._bandwidth * dt)
        self._dt = dt
        self._k1 = 1.0 - p * p
        self._k2 = -((1.0 - p) ** 2) / dt

    def set_dt(self, dt: float) -> None:
        """The next step's dt [s] (a measured period): the prediction integrates over it and the gain is placed
        for it, so the pole stays at bandwidth omega_v in continuous time; speed and bias kept."""
        if dt != self._dt:
            self._place(dt)

    @property
    def gains(self) -> tuple[float, float]:
        return self._k1, self._k2

    def initialise(self, speed: float) -> None:
        """Start at V = speed [m/s] with no bias."""
        self.speed = speed
        self.bias = 0.0
        self.initialised = True
        self._a_prev = float("nan")

    def reset(self) -> None:
        self.speed = 0.0
        self.bias = 0.0
        self._a_prev = 0.0
        self.initialised = False

    def predict(self, acceleration: float, *, speed_increment: float = 0.0) -> float:
        """Advance one step with the model acceleration a_model [m/s^2] of this step, plus a speed change [m/s]
        the model gives directly (an impulse, integrated exactly); returns the prior V."""
        a_prev = self._a_prev
        if a_prev != a_prev:  # first step after initialise: no previous sample, hold this one
            a_prev = acceleration
        self.speed += 0.5 * self._dt * (a_prev + acceleration) - self._dt * self.bias + speed_increment
        self._a_prev = acceleration
        return self.speed

    def update(self, measured_speed: float) -> float:
        """Correct with a measured speed [m/s]; returns the posterior V."""
        innovation = measured_speed - self.speed
        self.speed += self._k1 * innovation
        self.bias += self._k2 * innovation
        return self.speed

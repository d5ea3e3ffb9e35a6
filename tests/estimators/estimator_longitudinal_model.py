"""An independent straight-line EV model for the traction-estimator tests (written here, not the plant's).

Body, two free front wheels, two identical rear motor+wheel drives, linear tyres Fx = C_kappa (omega r - V)/V:
    M dV/dt = 2 Fx_r + 2 Fx_f - F_dr(V),          F_dr = 1/2 rho C_d A V^2 + f_r (M g - 2 Fz_f) tanh(V / v_band)
    J_w domega_f/dt = -r Fx_f - f_r Fz_f r tanh(omega_f r / v_band)
(the front tyres' rolling resistance acts on their wheels, as on a real tyre: a free-rolling front wheel carries
Fx_f = -f_r Fz_f, and slips by it; the rear tyres' share is left on the body: the reaction-torque observer sees the
drive force net of it either way)
    J domega_m/dt = K_t I - K_f omega_m - F_c tanh(omega_m / omega_eps) - G r Fx_r      (paper eqs 1, 4)
with the motor current I(t) given (the electrical dynamics of eq. 2 are not the estimator's business).
Integrated by RK4 with 20 substeps per 5 ms sample.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Car:
    mass: float = 260.0
    wheel_inertia: float = 0.23
    radius: float = 0.23
    gear: float = 0.25
    motor_inertia: float = 0.026975  # J_m + G^2 J_w
    kt: float = 0.5
    kf: float = 0.01
    fc: float = 0.15
    fc_band: float = 2.0
    slip_stiffness: float = 15000.0  # [N] per unit slip of a rear tyre (B_x C_x mu Fz of an FS slick at 650 N)
    front_slip_stiffness: float = 11650.0  # [N] of a front tyre: B_x C_x Fz_f = 19.98 x 583.3 (config/tyre.yaml)
    rho: float = 1.2
    drag_area: float = 1.0
    rolling: float = 0.015
    gravity: float = 9.80665
    rolling_band: float = 0.23
    front_wheel_load: float = 583.3  # [N] Fz_f per front tyre: M g l_r / (2 L) with Table III's l_f, l_r


@dataclass(frozen=True)
class Sample:
    t: float
    speed: float  # [m/s]
    front_wheel: float  # [rad/s]
    motor_speed: float  # [rad/s]
    current: float  # [A]
    reaction_torque: float  # [N m] G r Fx_r
    drive_force: float  # [N] Fx_r
    slip: float  # [-] (omega r - V) / (omega r)
    acceleration: float  # [m/s^2] dV/dt


def _derivatives(car: Car, x: tuple[float, float, float], current: float) -> tuple[tuple[float, float, float], float]:
    v, wf, wm = x
    denominator = max(abs(v), 0.5)
    fx_f = car.front_slip_stiffness * (wf * car.radius - v) / denominator
    fx_r = car.slip_stiffness * (wm * car.gear * car.radius - v) / denominator
    body_load = car.mass * car.gravity - 2.0 * car.front_wheel_load
    resistance = 0.5 * car.rho * car.drag_area * v * abs(v) + car.rolling * body_load * math.tanh(v / car.rolling_band)
    dv = (2.0 * fx_r + 2.0 * fx_f - resistance) / car.mass
    front_rolling = car.rolling * car.front_wheel_load * car.radius * math.tanh(wf * car.radius / car.rolling_band)
    dwf = (-car.radius * fx_f - front_rolling) / car.wheel_inertia
    load = car.fc * math.tanh(wm / car.fc_band) + car.gear * car.radius * fx_r
    dwm = (car.kt * current - car.kf * wm - load) / car.motor_inertia
    return (dv, dwf, dwm), fx_r


def simulate(car: Car, current: Callable[[float], float], *, v0: float, duration: float, dt: float = 0.005):
    """Samples every dt of a run from rolling freely at v0 [m/s] with the motor current profile current(t) [A]."""
    x = (v0, v0 / car.radius, v0 / (car.gear * car.radius))
    substeps = 20
    h = dt / substeps
    out = []
    for k in range(round(duration / dt)):
        t = k * dt
        rates, fx_r = _derivatives(car, x, current(t))
        wheel = x[2] * car.gear * car.radius
        out.append(Sample(t, x[0], x[1], x[2], current(t), car.gear * car.radius * fx_r, fx_r,
                          (wheel - x[0]) / max(wheel, x[0]), rates[0]))
        for j in range(substeps):
            s = t + j * h
            k1, _ = _derivatives(car, x, current(s))
            k2, _ = _derivatives(car, tuple(a + 0.5 * h * b for a, b in zip(x, k1, strict=True)), current(s + 0.5 * h))
            k3, _ = _derivatives(car, tuple(a + 0.5 * h * b for a, b in zip(x, k2, strict=True)), current(s + 0.5 * h))
            k4, _ = _derivatives(car, tuple(a + h * b for a, b in zip(x, k3, strict=True)), current(s + h))
            x = tuple(
                a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
            )
    return out

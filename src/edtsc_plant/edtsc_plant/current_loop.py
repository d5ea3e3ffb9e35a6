"""The SIL plant's inverter for ``command.interface: current``: a current loop on the motor model (paper eq. 1).

A torque-controlled inverter takes a phase-current set-point I* and closes its own current loop, many times
faster than the 5 ms control step. The plant integrates the motors in volts (eqs 1-2, model.py) with the terminal
voltage held over each step, so its inverter is modelled as the one voltage per step that makes the current reach
the set-point by the end of the step, a *deadbeat* current loop on the motor model itself. Over one step at
constant shaft speed omega_m, eq. 1 (L dI/dt = V - R I - K_b omega_m) is first order with time constant L/R:

    I(T) = I_ss + (I_0 - I_ss) a,   a = exp(-R T / L),   I_ss = (V - K_b omega_m) / R

and I(T) = I* gives

    V = K_b omega_m + R (I* - a I_0) / (1 - a),     I* clamped to +-motor.max_current.

Why this and not an ideal loop that sets I = I* at once (the alternative the issue names): the plant keeps its one
motor model and integrator, the electrical state stays continuous (the RK4 substeps see a smooth current), and
the inverter's limits act as they do on the voltage interface: the voltage then passes the same current window
K_b omega_m +- R I_max and supply limit (model.py), so a large step of I* is reached over more than one step, as
a real inverter's would be at its voltage limit. The loop reads the true phase current and shaft speed (an
inverter measures both itself, at a far higher rate than the car's 200 Hz feedback). What it leaves out: within
the step the shaft speed changes, and the back-EMF with it, so I(T) misses I* by about K_b d(omega_m) / R, which at
5 m/s^2 (0.4 rad/s of motor speed in 5 ms) is some 20 A of the 250 A of full throttle; the next step corrects it.
"""

from __future__ import annotations

import math

from edtsc_common.scalar import clamp

__all__ = ["deadbeat_voltage"]


def deadbeat_voltage(setpoint: float, current: float, motor_speed: float, *, back_emf_constant: float,
                     resistance: float, inductance: float, period: float, max_current: float) -> float:
    """The terminal voltage [V] that takes the motor current from ``current`` to the set-point in one period.

    Parameters
    ----------
    setpoint : float
        I* [A]; clamped to [-max_current, max_current]. Non-finite: 0 A (zero torque).
    current : float
        I_0 [A], the phase current now (the state of eq. 1).
    motor_speed : float
        omega_m [rad/s], the shaft speed now (held over the step).
    back_emf_constant : float
        K_b [V s/rad] per mechanical rad/s (eq. 2).
    resistance, inductance : float
        R [ohm] and L [H] of eq. 1.
    period : float
        T [s], the step over which the voltage is held.
    max_current : float
        I_max [A] of the inverter.

    Returns
    -------
    float
        V [V] (before the plant's current window and supply limit, model.py).
    """
    target = clamp(setpoint, -max_current, max_current) if math.isfinite(setpoint) else 0.0
    decay = math.exp(-resistance * period / inductance)
    return back_emf_constant * motor_speed + resistance * (target - decay * current) / (1.0 - decay)

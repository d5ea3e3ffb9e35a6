"""Per-motor current (torque) set-points for a torque-controlled inverter, from the same control law as the volts.

A car's inverter usually closes its own current loop and takes a current or torque set-point, not terminal
volts. The control law of this stack is written in volts (the paper's, eqs 42-44 and Table II); this module
turns each motor's voltage command into the current that the voltage would drive at steady state, through the
motor model (paper eqs 1-2):

    eq. 1:  L dI/dt = V - R I - K_b omega_m   ->   steady state  I = (V - K_b omega_m) / R.

Applied to the whole command this would be wrong by the wheel's own response: a voltage step dV on a gripping
wheel settles at dI = dV / Z(v), not dV / R, because the extra torque spins the wheel up against its tyre's
slip stiffness and the back-EMF takes most of dV back (the integrator's volts per ampere Z(v) = R + K_b K_t |v|
/ (C_x G^2 r^2), :mod:`edtsc_control.integrator`; 15 R at 100 km/h). So the set-point splits the command into
the differential action V_diff, which eq. 1 converts at the measured shaft speed, and the controllers'
correction V - V_diff, which is converted at Z(v), the rate at which the voltage path would have delivered it:

    I* = (V_diff - K_b omega_m) / R + (V - V_diff) / Z(v),     |I*| <= I_max,

so a torque-controlled inverter receives the currents that the voltage-driven motor reaches once its wheel has
settled, and the same gains mean the same yaw moment on either interface. The torque set-point is K_t I*
(eq. 1's torque law T_m = K_t I).

Both motors together (:func:`current_setpoints`, what the integrator sends): the first term is taken on the
common parts only, the mean V_diff (= the driver's V_cmd, eqs 42-44 split it antisymmetrically) at the mean
measured shaft speed, and the differential action's per-motor split goes with the corrections:

    I*_i = (mean(V_diff) - K_b mean(omega_m)) / R + (V_i - V_diff,i) / Z(v).

Why: eq. 1's first term per motor, at each motor's own measured speed, is a speed feedback of gain K_b / R
(57 A per rad/s) sampled at the 200 Hz control rate with one step of delay, on a shaft whose own mechanical rate
is K_t K_b / (R J) = 1060 1/s (J = 0.027 kg m^2, eq. 3): K_t K_b dt / (R J) = 5.3 > 2, so a wheel's speed
oscillation grows every step. Measured in closed loop (dlc100, fis): the per-motor form limit-cycled between
+-400 A within 0.25 s. (On the voltage interface the same back-EMF damping acts continuously, in the motor
itself.) The common term has no such feedback: the driver's V_cmd is K_b mean(omega_m) + throttle R I_max of the
same measured speeds (the driver model), so it is the pedal's current exactly. The differential action's split
matches the motors' back-EMFs to the wheels' kinematic speeds in a turn, so on the voltage interface it drives
no steady current difference: on the current interface it is an equal split of the drive current (an open
differential in torque), and the corrections alone make the difference, at Z(v).
"""

from __future__ import annotations

import math

from edtsc_common.scalar import clamp

__all__ = ["current_setpoint", "current_setpoints"]


def current_setpoint(voltage: float, differential_voltage: float, motor_speed: float, *, back_emf_constant: float,
                     resistance: float, volts_per_ampere: float, max_current: float) -> float:
    """The current set-point I* [A] of one motor.

    Parameters
    ----------
    voltage : float
        V [V], the motor's command from the integrator (differential action plus corrections).
    differential_voltage : float
        V_diff [V], the differential action's part of it (eqs 42-44).
    motor_speed : float
        omega_m [rad/s], the measured shaft speed.
    back_emf_constant : float
        K_b [V s/rad] (mechanical, config motor.yaml).
    resistance : float
        R [ohm], eq. 1.
    volts_per_ampere : float
        Z(v) [ohm] at the vehicle speed (>= R).
    max_current : float
        I_max [A], the inverter's limit (> 0).

    Returns
    -------
    float
        I* [A] within [-I_max, I_max]; NaN if any input is non-finite (the caller holds its last command).
    """
    if not (math.isfinite(voltage) and math.isfinite(differential_voltage) and math.isfinite(motor_speed)):
        return math.nan
    base = (differential_voltage - back_emf_constant * motor_speed) / resistance
    correction = (voltage - differential_voltage) / volts_per_ampere
    return clamp(base + correction, -max_current, max_current)


def current_setpoints(voltages: tuple[float, float], differential: tuple[float, float],
                      motor_speeds: tuple[float, float], *, back_emf_constant: float, resistance: float,
                      volts_per_ampere: float, max_current: float) -> tuple[float, float]:
    """I*_l, I*_r [A] of both motors (module docstring: the common term at the mean speed).

    Parameters
    ----------
    voltages : (2,) tuple of float
        V_l, V_r [V], the integrator's gated command.
    differential : (2,) tuple of float
        V_diff,l, V_diff,r [V], the differential action (eqs 42-44).
    motor_speeds : (2,) tuple of float
        omega_m,l, omega_m,r [rad/s], the measured shaft speeds.
    back_emf_constant, resistance, volts_per_ampere, max_current
        As :func:`current_setpoint`.

    Returns
    -------
    tuple of float
        Each within [-I_max, I_max]; NaN where an input is non-finite.
    """
    common_voltage = 0.5 * (differential[0] + differential[1])
    common_speed = 0.5 * (motor_speeds[0] + motor_speeds[1])
    kwargs = dict(back_emf_constant=back_emf_constant, resistance=resistance, volts_per_ampere=volts_per_ampere,
                  max_current=max_current)
    return (current_setpoint(common_voltage + voltages[0] - differential[0], common_voltage, common_speed, **kwargs),
            current_setpoint(common_voltage + voltages[1] - differential[1], common_voltage, common_speed, **kwargs))

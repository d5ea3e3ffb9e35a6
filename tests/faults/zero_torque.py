"""The plant's zero torque checked physically from a bag's ground truth (the ROS matrix's and the realtime rows'
integrator kill): shared by the tests that end a run on the inverters' command timeout."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from edtsc_bringup.bagio.reader import read_messages
from edtsc_common import topics
from edtsc_common.run import CONTROL_PERIOD


def assert_zero_torque_from(bag: Path, step: int, motor) -> np.ndarray:
    """From ``step`` on the motors run on zero torque (V = K_b omega_m, eq. 2 at I = 0), not 0 V: once the last
    command's current has decayed (5 L/R), the current stays inside the zero-order hold's error
    K_b max|omega_m(k+1) - omega_m(k)| / R, while 0 V at these speeds would ask more than the inverter's current
    limit on every step. Returns the motor speeds omega_m [rad/s] of every step (steps x 2)."""
    truth = [m for _, m in read_messages(bag, [topics.GROUND_TRUTH.name])[topics.GROUND_TRUTH.name]]
    omega_m = np.array([t.motor_speed for t in truth])
    current = np.abs(np.array([t.motor_current for t in truth]))
    settle = step + int(np.ceil(5 * motor.inductance / motor.resistance / CONTROL_PERIOD))
    bound = motor.back_emf_mechanical * np.abs(np.diff(omega_m[settle - 1:], axis=0)).max() / motor.resistance
    assert current[settle:].max() <= bound
    assert (motor.back_emf_mechanical * omega_m[step:] / motor.resistance).min() > motor.max_current
    return omega_m

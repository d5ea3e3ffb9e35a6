"""Open-loop runs of the plant's scenarios through the estimator cores, for the accuracy tests.

Both motors get the driver's voltage demand (no controller), the estimators see only the sensors, and every
estimate is compared with /sim/ground_truth's fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from edtsc_common.config import load_config
from edtsc_common.signals import MotorVoltage
from edtsc_estimators.factory import make_lateral_estimator, make_torque_observer
from edtsc_plant.params import load_plant_params
from edtsc_plant.simulator import PlantSimulator


@dataclass(frozen=True)
class Run:
    t: np.ndarray  # [s]
    drive_force: np.ndarray  # [N] (n, 2) estimated RL, RR
    drive_force_true: np.ndarray
    slip: np.ndarray  # [-] (n, 2) estimated RL, RR
    slip_true: np.ndarray
    speed: np.ndarray  # [m/s]
    speed_true: np.ndarray
    beta: np.ndarray  # [rad]
    beta_true: np.ndarray
    stiffness: np.ndarray  # [N/rad] (n, 2) estimated front, rear per tyre
    stiffness_true: np.ndarray
    ay_true: np.ndarray  # [m/s^2]
    valid: np.ndarray  # both estimates valid
    mu_true: np.ndarray  # [-] (n, 4) road friction under FL, FR, RL, RR


def run_open_loop(scenario: str, overrides: dict[str, Any] | None = None, *, seed: int = 1) -> Run:
    values = load_config(scenario=scenario, overrides=overrides or {}).values_dict()
    plant = PlantSimulator(load_plant_params(values), seed=seed)
    traction_core = make_torque_observer(values)
    lateral_core = make_lateral_estimator(values)
    rows = []
    la = None  # the torque observer takes the lateral estimate of the previous step, as in the node graph
    while not plant.finished:
        imu, wheels, feedback = plant.sensors()
        driver = plant.driver_input()
        truth = plant.ground_truth()
        tr = traction_core.step(feedback, wheels, imu, driver, la)
        la = lateral_core.step(imu, driver, wheels, feedback)
        rows.append((
            plant.time, tr.drive_force_left, tr.drive_force_right, *truth.drive_force,
            tr.slip_ratio_left, tr.slip_ratio_right, *truth.slip_ratio[2:], tr.vehicle_speed, truth.vx,
            la.body_slip_angle, truth.body_slip_angle, la.cornering_stiffness_front, la.cornering_stiffness_rear,
            truth.cornering_stiffness_front, truth.cornering_stiffness_rear, truth.ay, float(tr.valid and la.valid),
            *truth.mu,
        ))
        plant.step(MotorVoltage(driver.voltage_demand, driver.voltage_demand))
    a = np.array(rows)
    return Run(t=a[:, 0], drive_force=a[:, 1:3], drive_force_true=a[:, 3:5], slip=a[:, 5:7], slip_true=a[:, 7:9],
               speed=a[:, 9], speed_true=a[:, 10], beta=a[:, 11], beta_true=a[:, 12], stiffness=a[:, 13:15],
               stiffness_true=a[:, 15:17], ay_true=a[:, 17], valid=a[:, 18] > 0.5, mu_true=a[:, 19:23])


def pearson(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.corrcoef(x, y)[0, 1])


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def traction_force_correlation(run: Run) -> float:
    """Pearson r of estimated and true drive force over the traction samples (true force > 0) of both wheels."""
    mask = run.drive_force_true > 0.0
    return pearson(run.drive_force[mask], run.drive_force_true[mask])


def stiffness_errors_while_cornering(run: Run, *, settle: float = 2.0, lateral_acceleration: float = 1.0):
    """Relative errors (n, 2) of the stiffness estimates on the cornering samples (|a_y| >= 1 m/s^2) from
    ``settle`` seconds after the first one on: the issue's "within 2 s of cornering excitation"."""
    cornering = np.abs(run.ay_true) >= lateral_acceleration
    if not cornering.any():
        return np.zeros((0, 2))
    start = run.t[np.argmax(cornering)] + settle
    mask = cornering & (run.t >= start)
    return run.stiffness[mask] / run.stiffness_true[mask] - 1.0


def friction_step_time(run: Run) -> float:
    """When the first wheel meets a change of the road friction [s] (mu_jump: the front wheels, l_f + l_r before
    the rear ones)."""
    changed = np.any(run.mu_true != run.mu_true[0], axis=1)
    if not changed.any():
        raise ValueError("the road friction never changes in this run")
    return float(run.t[np.argmax(changed)])


def stiffness_errors_between(run: Run, start: float, end: float = np.inf, *, lateral_acceleration: float = 1.0):
    """Relative errors (n, 2) of the stiffness estimates on the cornering samples (|a_y| >= 1 m/s^2) with
    start <= t < end."""
    mask = (np.abs(run.ay_true) >= lateral_acceleration) & (run.t >= start) & (run.t < end)
    return run.stiffness[mask] / run.stiffness_true[mask] - 1.0


def summary(run: Run) -> dict[str, float]:
    errors = stiffness_errors_while_cornering(run)
    return {
        "force_r": traction_force_correlation(run),
        "slip_r": min(pearson(run.slip[:, j], run.slip_true[:, j]) for j in range(2)),
        "slip_rms": max(rms(run.slip[:, j] - run.slip_true[:, j]) for j in range(2)),
        "speed_rms": rms(run.speed - run.speed_true),
        "beta_rms_deg": float(np.degrees(rms(run.beta - run.beta_true))),
        "stiffness_within_10pct": float(np.mean(np.all(np.abs(errors) <= 0.10, axis=1))) if len(errors) else 1.0,
        "stiffness_max_error": float(np.abs(errors).max()) if len(errors) else 0.0,
    }

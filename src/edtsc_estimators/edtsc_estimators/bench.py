"""Per-step cost of the two estimator cores (a benchmark that prints figures, never a timed test).

``python -m edtsc_estimators.bench`` prints ``torque_observer_us_per_step``, ``lateral_estimator_us_per_step``,
their sum ``estimators_us_per_step``, and ``python_reference_ns_per_op`` (the time of one float multiply-add in a
Python loop on this machine, so figures from a loaded machine can be compared: CPython's typical 25-40 ns).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from edtsc_common.config import default_config_dir, read_yaml_tree
from edtsc_common.signals import DriverInput, ImuReading, MotorFeedback, WheelSpeeds
from edtsc_estimators.factory import make_lateral_estimator, make_torque_observer


def _inputs(steps: int, seed: int) -> list[tuple[ImuReading, DriverInput, WheelSpeeds, MotorFeedback]]:
    """A 20 m/s slalom with traction, sensor-like noise: the RLS gate opens on part of the steps, as on a road."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(steps):
        t = k * 0.005
        delta = 0.03 * math.sin(2.0 * math.pi * 0.5 * t)
        gamma = 0.35 * math.sin(2.0 * math.pi * 0.5 * t - 0.3) + 0.003 * rng.standard_normal()
        ay = 20.0 * gamma + 0.05 * rng.standard_normal()
        front = 20.0 / 0.23 + 0.02 * rng.standard_normal()
        current = 80.0 + 20.0 * math.sin(0.7 * t) + 0.5 * rng.standard_normal()
        motor = 20.4 / (0.25 * 0.23)
        out.append((ImuReading(gamma, 0.5, ay), DriverInput(delta, 0.4, 150.0),
                    WheelSpeeds(front - 1.3 * gamma, front + 1.3 * gamma, motor * 0.25, motor * 0.25),
                    MotorFeedback(current, current + 5.0, motor, motor)))
    return out


def _reference_ns_per_op(count: int = 200000) -> float:
    x, y = 0.0, 1.000001
    start = time.perf_counter()
    for _ in range(count):
        x = x * y + 1.0
    return (time.perf_counter() - start) / count * 1e9


def run_estimator_benchmark(*, steps: int = 20000, seed: int = 0) -> dict[str, float]:
    values = read_yaml_tree(Path(default_config_dir()) / "estimators.yaml")
    traction = make_torque_observer(values)
    lateral = make_lateral_estimator(values)
    inputs = _inputs(steps, seed)
    # the lateral estimates first, so the torque observer is timed with the previous step's one as in the graph
    start = time.perf_counter()
    updates = 0
    estimates = []
    for imu, driver, wheels, feedback in inputs:
        estimate = lateral.step(imu, driver, wheels, feedback)
        updates += estimate.rls_updated
        estimates.append(estimate)
    lateral_us = (time.perf_counter() - start) / steps * 1e6
    previous = [None, *estimates[:-1]]
    start = time.perf_counter()
    for (imu, driver, wheels, feedback), estimate in zip(inputs, previous, strict=True):
        traction.step(feedback, wheels, imu, driver, estimate)
    traction_us = (time.perf_counter() - start) / steps * 1e6
    figures = {
        "torque_observer_us_per_step": traction_us,
        "lateral_estimator_us_per_step": lateral_us,
        "estimators_us_per_step": traction_us + lateral_us,
        "rls_update_share": updates / steps,
        "python_reference_ns_per_op": _reference_ns_per_op(),
    }
    for name, value in figures.items():
        print(f"{name}: {value:.3f}")
    return figures


if __name__ == "__main__":
    run_estimator_benchmark()

"""Any finite input, however implausible, gives finite estimates (seeded random sequences)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from edtsc_common.signals import (
    DriverInput,
    ImuReading,
    LateralEstimate,
    MotorFeedback,
    TractionEstimate,
    WheelSpeeds,
)
from edtsc_estimators.lateral import LateralEstimator
from edtsc_estimators.torque_observer import TorqueObserver


def _finite(estimate) -> bool:
    return all(math.isfinite(float(getattr(estimate, f.name))) for f in dataclasses.fields(estimate))


def test_random_finite_inputs_give_finite_estimates(torque_params, lateral_params):
    """3000 steps of inputs drawn over wide ranges (standstill, reverse, 1e4-scale spikes, zero wheels), mixed
    with stretches of plausible driving: every field of every estimate stays finite."""
    rng = np.random.default_rng(42)
    traction, lateral = TorqueObserver(torque_params), LateralEstimator(lateral_params)
    e = None  # the torque observer takes the previous step's lateral estimate, as in the graph
    for k in range(3000):
        scale = 1e4 if k % 97 == 0 else (0.0 if k % 89 == 0 else 1.0)
        g, ax, ay, delta = rng.normal(0.0, [0.5, 3.0, 5.0, 0.1]) * max(scale, 1e-3)
        wheels = WheelSpeeds(*(rng.uniform(-5.0, 150.0, 4) * scale))
        feedback = MotorFeedback(*rng.normal(50.0, 100.0, 2) * scale, *rng.uniform(-20.0, 600.0, 2) * scale)
        imu = ImuReading(float(g), float(ax), float(ay))
        driver = DriverInput(float(delta), 0.5, 100.0)
        t = traction.step(feedback, wheels, imu, driver, e)
        e = lateral.step(imu, driver, wheels, feedback)
        assert isinstance(t, TractionEstimate) and isinstance(e, LateralEstimate)
        assert _finite(t) and _finite(e)
        assert lateral_params.stiffness_min * 0.05 <= e.cornering_stiffness_front

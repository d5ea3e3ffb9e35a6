"""Gyro and lateral-accelerometer zero offsets, learnt while the car runs straight (beyond the paper).

Why: the observer's kinematic path integrates a_y / v - gamma, so residual offsets b_gamma, b_ay shift the body
slip by (b_gamma + b_ay / v) / |lambda_1|: with a calibrated MEMS gyro's 0.002 rad/s and an accelerometer's
0.02 m/s^2, 0.046 deg at 10 m/s and lambda_1 = -5 1/s, 10-15 % of the rear slip angle of a 40 km/h lane change,
which is what the rear RLS regressor measures. Standard yaw-rate-sensor offset compensation of an ESC.
"""

from __future__ import annotations

import math
from collections import deque

from edtsc_estimators.params import LateralEstimatorParams

__all__ = ["SensorOffsets"]


class SensorOffsets:
    """Offsets ``yaw_rate`` [rad/s] and ``lateral_acceleration`` [m/s^2], subtracted from the readings.

    Straight: |delta| small, and |a_y| and |gamma| small after offset compensation and the regressor filter F(s)
    of the previous step (filtered, so sensor noise does not break a straight). A sample is learnt from once the
    straight has held for ``offset_time_constant`` before and after it (so neither a zero crossing in a slalom nor
    the first metres of a turn-in count, the readings being delayed by that much); there the true yaw rate and
    lateral acceleration are zero on average, and a first-order filter of that time constant follows them. Until
    the filter has seen as many samples as its memory (time constant / dt), the offset is the plain mean of the
    samples learnt so far (gain max(1 - exp(-dt / tau), 1 / n)): a filter started at zero would still hold a third
    of the offset after 0.55 s of learning, which is all a 100 km/h lane change gives it before its first turn-in
    (docs/ESTIMATOR_ACCURACY.md, 2026-12-16 evening). Standstill counts as straight.
    """

    __slots__ = ("_dt", "_dwell_steps", "_gain", "_learnt_samples", "_straight_steps", "_window",
                 "lateral_acceleration", "params", "yaw_rate")

    def __init__(self, params: LateralEstimatorParams, *, dt: float):
        self.params = params
        self._dt = dt
        self._gain = 1.0 - math.exp(-dt / params.offset_time_constant)
        self._dwell_steps = math.ceil(params.offset_time_constant / dt)
        self.reset()

    def set_dt(self, dt: float) -> None:
        """A measured step dt [s]: the filter's gain 1 - exp(-dt / tau) for it. The dwell and the delay window
        stay counted in steps of the configured period (a window that changed length with each step's jitter
        would drop or repeat samples); at the bounded jitter of ``sync.policy latest`` that is the same time."""
        if dt != self._dt:
            self._dt = dt
            self._gain = 1.0 - math.exp(-dt / self.params.offset_time_constant)

    def reset(self) -> None:
        self._straight_steps = 0
        self._learnt_samples = 0
        self._window: deque[tuple[float, float]] = deque()
        self.yaw_rate = 0.0
        self.lateral_acceleration = 0.0

    def compensate(
        self, yaw_rate: float, ay: float, steering: float, filtered_ay: float, filtered_yaw_rate: float
    ) -> tuple[float, float]:
        """The readings gamma [rad/s], a_y [m/s^2] minus the offsets, after learning from this step.

        steering: the applied road-wheel angle [rad]; filtered_ay, filtered_yaw_rate: F(s) of the compensated
        readings up to the previous step [m/s^2, rad/s] (the straight-running test).
        """
        p = self.params
        if (
            abs(steering) <= p.straight_steering_angle
            and abs(filtered_ay) <= p.straight_lateral_acceleration
            and abs(filtered_yaw_rate) <= p.straight_yaw_rate
        ):
            self._straight_steps += 1
        else:
            self._straight_steps = 0
        window = self._window
        window.append((yaw_rate, ay))
        if len(window) > self._dwell_steps:
            past_yaw_rate, past_ay = window.popleft()
            if self._straight_steps > 2 * self._dwell_steps:
                self._learnt_samples += 1
                k = self._gain
                if k < 1.0 / self._learnt_samples:  # the mean of the samples so far, until the filter's memory
                    k = 1.0 / self._learnt_samples
                self.yaw_rate += k * (past_yaw_rate - self.yaw_rate)
                self.lateral_acceleration += k * (past_ay - self.lateral_acceleration)
        return yaw_rate - self.yaw_rate, ay - self.lateral_acceleration

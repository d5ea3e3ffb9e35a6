"""The driver's adaptive curvature feed-forward lead: the lag between the curvature it asks for and the one it gets.

The driver model (driver.py) reads the path's curvature v T_ff,d ahead, so that the car's path curvature, which
lags the driver's demand, arrives on time. The best lead is that lag, and it is the car's: a car that follows its
steering sooner (a yaw controller tracking its reference) wants less lead than the same car without it, and
every car wants more at high speed (docs/CONTROL_DESIGN.md sections 10-11). A human driver learns it by driving;
this estimator does so from what the driver already sees, never from the controller or its mode:

  demanded curvature rate   u_k = (kappa_d,k - kappa_d,k-1) / dt               [1/(m s)] (kappa_d: driver.py)
  achieved path curvature   kappa_a = (gamma + d beta / dt) / v                 [1/m] (the CG's course rate over
                            its speed, beta = atan2(v_y, v_x); the path error is the CG's, so the CG's course,
                            not the heading, is what the lead has to put on time)
  achieved curvature rate   y_k = (kappa_a,k - kappa_a,k-1) / dt               [1/(m s)]
  running cross-correlation R_j <- lambda R_j + y_k u_k-j, j = 0 .. J          (lambda = exp(-dt / tau_R): an
                            exponential memory of tau_R; the rates, not the curvatures, so that only curvature
                            changes count and steady cornering does not flatten the peak)
  energies                  R_uu <- lambda R_uu + u_k^2,  R_yy <- lambda R_yy + y_k^2
  lag                       tau_hat = dt (j* + d), j* = argmax_j R_j, d the vertex of the parabola through
                            R_j*-1, R_j*, R_j*+1 (sub-sample resolution)
  accepted when             sqrt((1 - lambda) R_uu) >= u_min (enough curvature change in the memory) and
                            R_j* / sqrt(R_uu R_yy) >= rho_min (the car's curvature does follow the demand)
  lead target               T* = clip(tau_hat + T_0, T_min, T_max)             [s] (T_0 a fixed part)
  lead                      T_ff,d <- T_ff,d + min(1, dt / tau_T) (T* - T_ff,d), from the configured
                            ``driver.feedforward_time`` until the first accepted estimate.

For a car whose curvature is the demand delayed by tau (kappa_a(t) = kappa_d(t - tau)), R_j peaks at j = tau / dt
and the lead converges to tau + T_0: reading the path tau ahead then cancels the delay exactly. For a first-order
lag of time constant tau_c, the peak of the rates' correlation sits near tau_c for manoeuvres slower than the lag
(the phase delay atan(w tau_c) / w -> tau_c for w tau_c << 1) and earlier for fast ones. The estimate is an
identification of the chain from demand to path, not a loop on the error, so it cannot make the driver unstable;
the clip bounds the lead whatever the data (a slide, a spin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LeadAdaptationParams", "LeadEstimator"]


@dataclass(frozen=True)
class LeadAdaptationParams:
    """The estimator's numbers (config/driver.yaml, ``driver.feedforward_*``; all in SI)."""

    initial_lead: float  # [s] T_ff,d before the first accepted estimate (driver.feedforward_time)
    max_lag: float  # [s] J dt, the largest lag searched
    memory: float  # [s] tau_R
    offset: float  # [s] T_0
    lead_min: float  # [s] T_min
    lead_max: float  # [s] T_max
    min_excitation: float  # [1/(m s)] u_min
    min_correlation: float  # [-] rho_min
    time_constant: float  # [s] tau_T
    min_speed: float  # [m/s] below it the course rate over the speed is ill-conditioned: no update


class LeadEstimator:
    """Online estimate of the curvature lag and the feed-forward lead of the driver; :meth:`update` once a step.

    Parameters
    ----------
    params : LeadAdaptationParams
        The estimator's numbers.
    dt : float
        Control period [s].
    """

    def __init__(self, params: LeadAdaptationParams, dt: float) -> None:
        self.params = params
        self.dt = float(dt)
        self.lags = max(2, round(params.max_lag / self.dt))  # J
        self._forget = math.exp(-self.dt / params.memory)  # lambda
        self._gain = min(1.0, self.dt / params.time_constant) if params.time_constant > 0.0 else 1.0
        self.lead = params.initial_lead  # T_ff,d [s]
        self.lag: float | None = None  # tau_hat [s], None until the first accepted estimate
        self._u = [0.0] * (self.lags + 1)  # u_k-j at index (head - j) mod (J + 1): a ring buffer
        self._head = 0
        self._r = [0.0] * (self.lags + 1)  # R_j
        self._ruu = 0.0
        self._ryy = 0.0
        self._previous: tuple[float, float, float] | None = None  # kappa_d, kappa_a, beta of the last step

    def update(self, demanded_curvature: float, yaw_rate: float, vx: float, vy: float) -> float:
        """One step: the demand ``demanded_curvature`` kappa_d [1/m] of this step and the true ``yaw_rate``
        [rad/s], ``vx``, ``vy`` [m/s] (body frame) that it acts on. Returns the lead T_ff,d [s] for the next step.
        """
        speed = math.hypot(vx, vy)
        if speed < self.params.min_speed:
            self._previous = None  # a gap: no rate across it
            return self.lead
        beta = math.atan2(vy, vx)
        previous = self._previous
        if previous is None:
            self._previous = (demanded_curvature, yaw_rate / speed, beta)
            return self.lead
        achieved = (yaw_rate + (beta - previous[2]) / self.dt) / speed  # kappa_a
        self._previous = (demanded_curvature, achieved, beta)
        self._correlate((demanded_curvature - previous[0]) / self.dt, (achieved - previous[1]) / self.dt)
        self._estimate()
        return self.lead

    def _correlate(self, u: float, y: float) -> None:
        n = self.lags + 1
        self._head = (self._head + 1) % n
        self._u[self._head] = u
        lam = self._forget
        r, buf, head = self._r, self._u, self._head
        for j in range(n):
            r[j] = lam * r[j] + y * buf[(head - j) % n]
        self._ruu = lam * self._ruu + u * u
        self._ryy = lam * self._ryy + y * y

    def _estimate(self) -> None:
        p = self.params
        if math.sqrt((1.0 - self._forget) * self._ruu) < p.min_excitation:
            return
        r = self._r
        best = max(range(len(r)), key=r.__getitem__)
        if r[best] < p.min_correlation * math.sqrt(self._ruu * self._ryy):
            return
        shift = 0.0
        if 0 < best < len(r) - 1:
            curvature = r[best - 1] - 2.0 * r[best] + r[best + 1]
            if curvature < 0.0:
                shift = 0.5 * (r[best - 1] - r[best + 1]) / curvature
        self.lag = (best + shift) * self.dt
        target = min(max(self.lag + p.offset, p.lead_min), p.lead_max)
        self.lead += self._gain * (target - self.lead)

"""The driver's adaptive curvature feed-forward lead: the lag between its steering and the car's path curvature.

The driver model (driver.py) reads the path's curvature v T_ff,d ahead, so that the car's path curvature, which
lags the steering, arrives on time. The best lead is the whole lag from the driver's intent to the car's path:
its own neuromuscular lag tau_s (which a driver knows: driver.steering_time_constant) plus the car's, and the car's
part differs between cars: a car that follows its steering sooner (a yaw controller tracking its reference) wants
less lead than the same car without it, and every car wants more at high speed (docs/CONTROL_DESIGN.md sections
10-11). A human driver learns it by driving; this estimator does so from what the driver already sees (its own
steering and the true motion), never from the controller or its mode:

  steering rate             u_k = (delta_k - delta_k-1) / dt                   [rad/s]
  achieved path curvature   kappa_a = (gamma + d beta / dt) / v                 [1/m] (the CG's course rate over
                            its speed, beta = atan2(v_y, v_x); the path error is the CG's, so the CG's course,
                            not the heading, is what the lead has to put on time)
  achieved curvature rate   y_k = (kappa_a,k - kappa_a,k-1) / dt               [1/(m s)]
  running cross-correlation R_j <- lambda R_j + u_k-J y_k-J+j, j = -N .. J      (lambda = exp(-dt / tau_R): an
                            exponential memory of tau_R; the rates, not the curvatures, so that only curvature
                            changes count and steady cornering does not flatten the peak; each steering change
                            against its whole response window at once, so that no lag is favoured for having seen
                            more data; negative lags because in closed loop, at low speed, the peak can sit
                            slightly before the steering: the front force feeds the lateral acceleration through
                            at once, and the driver's feedback reacts to the car)
  energies                  R_uu <- lambda R_uu + u_k-J^2,  R_yy,j <- lambda R_yy,j + y_k-J+j^2
  normalised correlation    rho_j = R_j / sqrt(R_uu R_yy,j)  (per lag: by Cauchy-Schwarz rho_j <= 1 with
                            equality only where y is the delayed u, so a pure delay is found exactly whatever the
                            excitation; the raw R_j favours lags whose window holds a larger response, measured
                            -14 ms on a zero delay with two beating sines and a 2 s memory)
  lag                       tau_hat = dt (j* + d), j* = argmax_j rho_j, d the vertex of the parabola through
                            rho_j*-1, rho_j*, rho_j*+1 (sub-sample resolution)
  accepted when             sqrt((1 - lambda) R_uu) >= u_min (enough steering change in the memory) and
                            rho_j* >= rho_min (the car's curvature does follow the steering)
  lead target               T* = clip(tau_s + tau_hat + T_0, T_min, T_max)     [s] (T_0 a fixed part)
  lead                      T_ff,d <- T_ff,d + min(1, dt / tau_T) (T* - T_ff,d), from the configured
                            ``driver.feedforward_time`` until the first accepted estimate, and only in the steps
                            the driver allows it: where the path's curvature is the same (within kappa_tol) over
                            every read point the lead can take, v [T_min, T_max] ahead, so that re-timing never
                            moves the feed-forward itself. A driver re-times between manoeuvres, not inside one:
                            the lead moved inside a lane change's S-bend (measured: 0.15 -> 0.06 s within 0.5 s
                            at 40 km/h) shifts the read point by ~1 m and produced 85 % of that run's path error.

For a car whose path curvature is its steering's delayed by D (kappa_a(t) = c delta(t - D)), rho_j peaks at
j = D / dt and the lead converges to tau_s + D + T_0: reading the path that far ahead cancels the delay. For a
first-order lag tau_c and a sine of angular frequency w, the peak sits at the phase delay atan(w tau_c) / w (tau_c
for w tau_c << 1). The estimate identifies the chain from steering to path; it is not a gradient loop on the path
error (whose optimum, measured, is sharp: 20 ms of lead double dlc40's error), and the clip bounds the lead
whatever the data (a slide, a spin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LeadAdaptationParams", "LeadEstimator"]


@dataclass(frozen=True)
class LeadAdaptationParams:
    """The estimator's numbers (config/driver.yaml, ``driver.feedforward_*``; all in SI)."""

    initial_lead: float  # [s] T_ff,d before the first accepted estimate (driver.feedforward_time)
    min_lag: float  # [s] -N dt, the earliest lag searched (<= 0)
    max_lag: float  # [s] J dt, the latest lag searched
    memory: float  # [s] tau_R
    offset: float  # [s] T_0
    driver_lag: float  # [s] tau_s, the driver's own neuromuscular lag (it knows it)
    lead_min: float  # [s] T_min
    lead_max: float  # [s] T_max
    min_excitation: float  # [rad/s] u_min
    min_correlation: float  # [-] rho_min
    time_constant: float  # [s] tau_T
    min_speed: float  # [m/s] below it the course rate over the speed is ill-conditioned: no update


class LeadEstimator:
    """Online estimate of the steering-to-path-curvature lag and the driver's feed-forward lead.

    Call :meth:`update` once a control step; :attr:`lead` is T_ff,d [s], :attr:`lag` tau_hat [s] (None until the
    first accepted estimate).

    Parameters
    ----------
    params : LeadAdaptationParams
        The estimator's numbers.
    dt : float
        Control period [s].
    """

    def __init__(self, params: LeadAdaptationParams, dt: float) -> None:
        if params.min_lag > 0.0 or params.max_lag <= params.min_lag:
            raise ValueError("lead estimator: needs min_lag <= 0 < max_lag")
        self.params = params
        self.dt = float(dt)
        self.early = round(-params.min_lag / self.dt)  # N
        self.late = max(2, round(params.max_lag / self.dt))  # J
        self._forget = math.exp(-self.dt / params.memory)  # lambda
        self._gain = min(1.0, self.dt / params.time_constant) if params.time_constant > 0.0 else 1.0
        self.lead = params.initial_lead
        self.lag: float | None = None
        size = self.early + self.late + 1
        self._u = [0.0] * size  # u_k-i and y_k-i at index (head - i) mod size: ring buffers of N + J + 1
        self._y = [0.0] * size
        self._head = 0
        self._r = [0.0] * size  # R_j at index j + N, j = -N .. J
        self._q = [0.0] * size  # R_yy,j, same indexing
        self._ruu = 0.0
        self._previous: tuple[float, float, float] | None = None  # delta, kappa_a, beta of the last step

    def update(self, steering_angle: float, yaw_rate: float, vx: float, vy: float, *,
               retime: bool = True) -> float:
        """One step of the estimate, and of the lead if ``retime``.

        Parameters
        ----------
        steering_angle : float
            delta [rad], the driver's steering output of this step.
        yaw_rate : float
            True yaw rate gamma [rad/s].
        vx, vy : float
            True CG velocity in the body frame [m/s].
        retime : bool
            Whether the lead may move this step (the driver allows it only where moving it does not change the
            feed-forward: driver.py).

        Returns
        -------
        float
            The lead T_ff,d [s] for the next step.
        """
        speed = math.hypot(vx, vy)
        if speed < self.params.min_speed:
            self._previous = None  # a gap: no rate across it
            return self.lead
        beta = math.atan2(vy, vx)
        previous = self._previous
        if previous is None:
            self._previous = (steering_angle, yaw_rate / speed, beta)
            return self.lead
        achieved = (yaw_rate + (beta - previous[2]) / self.dt) / speed  # kappa_a
        self._previous = (steering_angle, achieved, beta)
        self._correlate((steering_angle - previous[0]) / self.dt, (achieved - previous[1]) / self.dt)
        self._estimate()
        if retime and self.lag is not None:
            p = self.params
            target = min(max(p.driver_lag + self.lag + p.offset, p.lead_min), p.lead_max)  # T*
            self.lead += self._gain * (target - self.lead)
        return self.lead

    def _correlate(self, u: float, y: float) -> None:
        # the steering change u_k-J against every response around it, y_k-J-N .. y_k: each enters all lags at once,
        # so that no lag is favoured for having seen more of the response (at the price of estimating J dt late)
        size = len(self._u)
        self._head = (self._head + 1) % size
        self._u[self._head] = u
        self._y[self._head] = y
        first = (self._head + 1) % size  # index of k - J - N
        u_old = self._u[(first + self.early) % size]  # u_k-J
        lam = self._forget
        r, q, ys = self._r, self._q, self._y
        for i in range(size):
            y_i = ys[(first + i) % size]
            r[i] = lam * r[i] + u_old * y_i
            q[i] = lam * q[i] + y_i * y_i
        self._ruu = lam * self._ruu + u_old * u_old

    def _estimate(self) -> None:
        p = self.params
        if math.sqrt((1.0 - self._forget) * self._ruu) < p.min_excitation:
            return
        # rho_j sqrt(R_uu): the normalised correlation of each lag, up to the factor common to all
        r = [r_j / math.sqrt(q_j) if q_j > 0.0 else 0.0 for r_j, q_j in zip(self._r, self._q, strict=True)]
        best = max(range(len(r)), key=r.__getitem__)
        if r[best] < p.min_correlation * math.sqrt(self._ruu):
            return
        shift = 0.0
        if 0 < best < len(r) - 1:
            curvature = r[best - 1] - 2.0 * r[best] + r[best + 1]
            if curvature < 0.0:
                shift = 0.5 * (r[best - 1] - r[best + 1]) / curvature
        self.lag = (best - self.early + shift) * self.dt

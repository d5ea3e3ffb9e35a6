"""The road-friction path beyond the linear tyre region and its hand-over with the RLS (beyond the paper).

An EKF over [beta_m, mu] (friction.py) fits the two axle forces with the estimator's nominal magic-formula shape
scaled by a common road friction mu, F_axle = mu Fz f(alpha, kappa), which is identifiable in steady cornering
too. When its mu is certain (sqrt(P_mu) <= friction_authority_std) and an axle is beyond the RLS's linear region
(|F[Y]| > 2 C linear_slip_angle), it has authority: the observer's next step uses the secant stiffnesses
mu Phi / (2 tan alpha) of the operating point, the stiffness that reproduces the saturating axle force in its
linear model, and, in quasi-steady operation (|F[dgamma/dt]| < friction_steady_yaw_acceleration), theta is set
to the linearised mu B C Fz_static / 2 per tyre and its variance to P_mu (B C Fz_static / 2)^2 (so the output is
mu B C Fz / 2 and the RLS resumes from it, with the friction path's certainty, in the linear region).
Quasi-steady only, because the EKF's measurement model is the static tyre curve of the filtered slip angles,
mu Phi(F[alpha]), against the filtered force F[Fy(alpha)]: F(s) and the concave tyre curve commute only while
alpha changes slowly against F(s) and the relaxation lag, and in a fast unwind from the limit F[Fy(alpha)] <
Fy(F[alpha]) reads as low friction (skidpad exit: 12 % low stiffnesses when written into theta; the figures in
config/estimators.yaml and docs/ESTIMATOR_ACCURACY.md). Elsewhere the paper's RLS and observer run unchanged.
"""

from __future__ import annotations

from edtsc_estimators.filters import FirstOrderLowPass
from edtsc_estimators.friction import FrictionEKF, NominalTyre
from edtsc_estimators.lateral.loads import AxleLoads
from edtsc_estimators.lateral.rls import CorneringStiffnessRLS
from edtsc_estimators.params import LateralEstimatorParams

__all__ = ["FrictionHandover"]


class FrictionHandover:
    """The friction EKF (``ekf``) with its input filters, and the hand-over state: ``authority`` (the observer's
    next step runs on ``secant_front``, ``secant_rear`` [N/rad], per tyre)."""

    __slots__ = (
        "_authority_variance", "_linear_front_per_mu", "_linear_rear_per_mu", "_slip_front_relaxed",
        "_slip_rear_relaxed", "authority", "ekf", "kappa_left_filter", "kappa_right_filter", "loads", "params",
        "secant_front", "secant_rear", "slip_front_filter", "slip_rear_filter",
    )

    def __init__(
        self, params: LateralEstimatorParams, *, front: NominalTyre, rear: NominalTyre, loads: AxleLoads,
        cutoff: float, dt: float,
    ):
        p = params
        self.params = params
        self.loads = loads
        # the axle slip angles at beta = 0 and the rear slip ratios through the same F(s) as the forces
        self.slip_front_filter = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # delta - l_f gamma / v [rad]
        self.slip_rear_filter = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # l_r gamma / v [rad]
        self.kappa_left_filter = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # kappa_RL [-]
        self.kappa_right_filter = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # kappa_RR [-]
        self.ekf = FrictionEKF(
            front=front, rear=rear, initial_friction=p.initial_friction,
            initial_variance=p.friction_initial_variance, friction_min=p.friction_min, friction_max=p.friction_max,
            body_slip_random_walk=p.body_slip_random_walk, friction_random_walk=p.friction_random_walk,
            measurement_variance_front=p.measurement_variance_front,
            measurement_variance_rear=p.measurement_variance_rear, slip_angle_uncertainty=p.slip_angle_uncertainty,
            dt=dt,
        )
        self._authority_variance = p.friction_authority_std * p.friction_authority_std
        # linearised per-tyre stiffness at static load per unit of mu: B C Fz_static / 2 (the RLS's theta)
        self._linear_front_per_mu = 0.5 * front.cornering_coefficient * loads.static_front
        self._linear_rear_per_mu = 0.5 * rear.cornering_coefficient * loads.static_rear
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next update of F(s) and of the friction EKF's prediction, the state kept."""
        for f in (self.slip_front_filter, self.slip_rear_filter, self.kappa_left_filter, self.kappa_right_filter):
            f.set_dt(dt)
        self.ekf.set_dt(dt)

    def reset(self) -> None:
        for f in (self.slip_front_filter, self.slip_rear_filter, self.kappa_left_filter, self.kappa_right_filter):
            f.reset()
        self.ekf.reset()
        self._slip_front_relaxed = self._slip_rear_relaxed = 0.0  # relaxed slip angles at beta = 0 [rad]
        self.authority = False
        self.secant_front = self.secant_rear = 0.0  # [N/rad]

    def step(
        self, rls: CorneringStiffnessRLS, excited: bool, beta: float, delta: float, yaw_rate: float, v: float,
        ay_f: float, gamma_f: float, force_f: float, force_r: float, load_f: float, load_r: float,
        kappa_left: float, kappa_right: float, relax: float, beyond_linear: bool, gamma_dot_f: float,
    ) -> None:
        """One step of the friction path; may write theta and its variance into ``rls`` (module docstring).

        Parameters
        ----------
        excited : settled and |F[a_y]| >= excitation_lateral_acceleration: the EKF updates; otherwise it only
            predicts and its beta_m follows the observer's ``beta`` [rad].
        delta, yaw_rate, v : the applied steering [rad], the compensated yaw rate [rad/s], the speed [m/s].
        ay_f, gamma_f, gamma_dot_f : F[a_y] [m/s^2], F[gamma] [rad/s], F[dgamma/dt] [rad/s^2].
        force_f, force_r : the filtered axle lateral forces [N], the front in the wheel frame.
        load_f, load_r : the axle load factors [-]; kappa_left, kappa_right: the rear ISO slip ratios [-].
        relax : the relaxation lag's per-step gain [-]; beyond_linear: an axle beyond the RLS's linear region.
        """
        p = self.params
        # the slip angles at beta = 0 through the relaxation lag sigma / v, then F(s)
        self._slip_front_relaxed += relax * (delta - p.cg_to_front_axle * yaw_rate / v - self._slip_front_relaxed)
        self._slip_rear_relaxed += relax * (p.cg_to_rear_axle * yaw_rate / v - self._slip_rear_relaxed)
        slip_front = self.slip_front_filter.update(self._slip_front_relaxed)
        slip_rear = self.slip_rear_filter.update(self._slip_rear_relaxed)
        # the rear ISO slip ratios through F(s)
        kappa_left = self.kappa_left_filter.update(kappa_left)
        kappa_right = self.kappa_right_filter.update(kappa_right)
        ekf = self.ekf
        ekf.predict(ay_f / v - gamma_f)  # dbeta/dt = a_y / v - gamma, through F(s)
        if not excited:
            ekf.hold_body_slip(beta)
            self.authority = False
            return
        loads = self.loads
        load_front = load_f * loads.static_front
        half_rear = 0.5 * load_r * loads.static_rear
        transfer = loads.rear_lateral_transfer_per_accel * ay_f  # a_y > 0 (left turn) loads the right wheels
        load_rl = half_rear - transfer
        load_rr = half_rear + transfer
        ekf.update(force_f, force_r, slip_front, slip_rear, load_front, load_rl if load_rl > 0.0 else 0.0,
                   load_rr if load_rr > 0.0 else 0.0, kappa_left, kappa_right)
        self.authority = authority = beyond_linear and ekf.p_mm <= self._authority_variance
        if authority:
            self.secant_front = ekf.secant_front
            self.secant_rear = ekf.secant_rear
        if authority and abs(gamma_dot_f) < p.friction_steady_yaw_acceleration:
            self._write_rls(rls)

    def _write_rls(self, rls: CorneringStiffnessRLS) -> None:
        """theta = mu B C Fz_static / 2 per tyre, and its variance P_mu (B C Fz_static / 2)^2, both bounded: the
        RLS resumes from this figure with the friction path's certainty, not with the variance it had before (a
        weak transient sample after a hairpin's unwind must not pull a rarely-updated rear estimate off)."""
        p = self.params
        ekf = self.ekf
        mu = ekf.mu
        c_min, c_max = p.stiffness_min, p.stiffness_max
        front = mu * self._linear_front_per_mu
        rear = mu * self._linear_rear_per_mu
        rls.front = c_min if front < c_min else (c_max if front > c_max else front)
        rls.rear = c_min if rear < c_min else (c_max if rear > c_max else rear)
        v_min, v_max = p.variance_min, p.variance_max
        p_mm = ekf.p_mm
        front = p_mm * self._linear_front_per_mu * self._linear_front_per_mu
        rear = p_mm * self._linear_rear_per_mu * self._linear_rear_per_mu
        rls.variance_front = v_min if front < v_min else (v_max if front > v_max else front)
        rls.variance_rear = v_min if rear < v_min else (v_max if rear > v_max else rear)

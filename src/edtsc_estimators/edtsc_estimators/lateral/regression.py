"""The regression signals of the RLS (paper eqs 26-30): the axle forces from the body's balances and the
regressors, both through the same F(s) (eq. 30's filter).

The axle forces follow from the lateral force and yaw moment balances of the body (exact, with the measured a_y,
the yaw acceleration and the motor yaw moment N_z):
    2 Y_f cos(delta) = (l_r M a_y + I dgamma/dt - N_z) / L,     2 Y_r = (l_f M a_y - I dgamma/dt + N_z) / L
(the errata of eqs 26-27 in rls.py). Regressors (eq. 30), per axle, times the load factor n (loads.py), the
nominal tyre's secant ratio r (secant.py) and through the tyres' relaxation lag sigma / v (the force follows the
slip angle by sigma / v, so a fast turn-in does not read as a soft tyre):
    xi_f = -2 (beta^ + l_f gamma / v - delta) cos(delta) n_f r_f,     xi_r = -2 (beta^ - l_r gamma / v) n_r r_r
F(s) = w / (s + w) keeps the regression exact and makes the yaw acceleration proper: F[dgamma/dt] =
w (gamma - F[gamma]). Every signal is filtered every step, so the filters stay continuous through gate changes.
"""

from __future__ import annotations

from edtsc_estimators.filters import FirstOrderLowPass
from edtsc_estimators.params import LateralEstimatorParams

__all__ = ["RegressionSignals"]


class RegressionSignals:
    """The named F(s) filters of a_y, gamma, N_z and the two regressors, and the relaxed regressors."""

    __slots__ = (
        "_xi_front_relaxed", "_xi_rear_relaxed", "lateral_acceleration", "params", "regressor_front",
        "regressor_rear", "yaw_moment", "yaw_rate",
    )

    def __init__(self, params: LateralEstimatorParams, *, dt: float):
        self.params = params
        cutoff = params.regressor_filter_cutoff
        self.lateral_acceleration = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # F[a_y] [m/s^2]
        self.yaw_rate = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # F[gamma] [rad/s]
        self.yaw_moment = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # F[N_z] [N m]
        self.regressor_front = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # F[xi_f] [rad]
        self.regressor_rear = FirstOrderLowPass(cutoff=cutoff, dt=dt)  # F[xi_r] [rad]
        self.reset()

    def set_dt(self, dt: float) -> None:
        """F(s)'s step [s] for the next update (filters.FirstOrderLowPass.set_dt), the state kept."""
        for f in (self.lateral_acceleration, self.yaw_rate, self.yaw_moment, self.regressor_front,
                  self.regressor_rear):
            f.set_dt(dt)

    def reset(self) -> None:
        for f in (self.lateral_acceleration, self.yaw_rate, self.yaw_moment, self.regressor_front,
                  self.regressor_rear):
            f.reset()
        self._xi_front_relaxed = self._xi_rear_relaxed = 0.0  # eq. 30 regressors through the relaxation lag

    def measurements(self, ay: float, yaw_rate: float, yaw_moment: float) -> tuple[float, float, float]:
        """(F[a_y] [m/s^2], F[dgamma/dt] = s F(s) gamma [rad/s^2], F[N_z] [N m]) of this step's signals."""
        ay_f = self.lateral_acceleration.update(ay)
        gamma_dot_f = self.params.regressor_filter_cutoff * (yaw_rate - self.yaw_rate.update(yaw_rate))
        return ay_f, gamma_dot_f, self.yaw_moment.update(yaw_moment)

    def relax_regressors(self, beta: float, delta: float, yaw_rate: float, v: float, cos_delta: float,
                         relax: float) -> None:
        """Eq. 30's slip terms at the observer's beta^ [rad] through the relaxation lag (per-step gain relax)."""
        p = self.params
        xi_front_now = -2.0 * (beta + p.cg_to_front_axle * yaw_rate / v - delta) * cos_delta
        self._xi_front_relaxed += relax * (xi_front_now - self._xi_front_relaxed)
        self._xi_rear_relaxed += relax * (-2.0 * (beta - p.cg_to_rear_axle * yaw_rate / v) - self._xi_rear_relaxed)

    def regressors(self, load_f: float, ratio_f: float, load_r: float, ratio_r: float) -> tuple[float, float]:
        """The filtered regressors (xi_f, xi_r) [rad], times the load factors and the secant ratios [-]."""
        xi_f = self.regressor_front.update(self._xi_front_relaxed * load_f * ratio_f)
        return xi_f, self.regressor_rear.update(self._xi_rear_relaxed * load_r * ratio_r)

    def axle_forces(self, ay_f: float, gamma_dot_f: float, nz_f: float) -> tuple[float, float]:
        """(2 Y_f cos(delta), 2 Y_r) [N] from the filtered balances (module docstring)."""
        p = self.params
        wheelbase = p.cg_to_front_axle + p.cg_to_rear_axle
        inertia_term = p.yaw_inertia * gamma_dot_f - nz_f  # I dgamma/dt - N_z [N m], filtered
        force_f = (p.cg_to_rear_axle * p.vehicle_mass * ay_f + inertia_term) / wheelbase
        return force_f, (p.cg_to_front_axle * p.vehicle_mass * ay_f - inertia_term) / wheelbase

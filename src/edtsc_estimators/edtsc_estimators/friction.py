"""Road-friction scale and model body slip from the axle forces with the nominal tyre shape (beyond the paper).

Why. The paper's RLS (eqs 26-33) regresses the axle forces on the slip angles with a *linear* tyre, so it can learn
only in the linear region (|alpha| <= linear_slip_angle) and only from transients (in steady cornering the
front/rear split is not identifiable: the force and yaw-moment balances fix the understeer gradient, not the two
stiffnesses). After a step from a dry to a wet road in steady cornering the car runs at 80-100 % of the new grip:
the RLS gates stay shut, the stiffnesses stay dry (100 % too high) and the observer, fed with them, puts the body
slip ~2 deg off. The plant's tyre (and any real tyre to first order) scales with the road: Fy = mu Fz f(alpha),
with a shape f that does not depend on mu (tyre.py: B = u*/tan(alpha*) from the peak slip, independent of mu).
With the shape known (the estimator's nominal copy of the tyre data), the two balance equations of the body

    F_f = mu Phi_f(beta),   Phi_f = Fz_f f_f(tan alpha_f),              alpha_f = delta - beta - l_f gamma / v
    F_r = mu Phi_r(beta),   Phi_r = sum_{RL, RR} Fz_i g_r(tan alpha_r, kappa_i),   alpha_r = l_r gamma / v - beta

have two unknowns, the body slip beta and the friction scale mu, common to both axles: identifiable even in
steady cornering, because the two axles' shapes differ (front peak 0.15 rad, rear 0.11 rad). F_f [N] is the front
axle's lateral force in the wheel frame (the balance's 2 Y_f cos(delta) / cos(delta)), F_r [N] the rear's;
Fz [N] the axle / wheel loads. The information on mu grows with the tyre's non-linearity: near the peak F ~ mu Fz
is insensitive to the slip angle, so the saturated axle measures mu and the other one then fixes beta. In the
linear region mu and beta are only weakly separable (through the understeer angle delta - L gamma / v alone), and
the paper's RLS is in charge there (lateral/).

f is the pure-slip magic formula (Pacejka 2006, eq. 4.49) normalised by D = mu Fz,
    f(x) = sin(C atan(B x - E (B x - atan(B x)))),   B = u* / tan(alpha*),  u* - E (u* - atan u*) = tan(pi / (2 C)),
and g_r the combined-slip form of the driven rear wheels (the normalised-slip method; s_x = kappa / kappa*,
s_y = tan(alpha) / tan(alpha*), rho = sqrt(s_x^2 + s_y^2)):
    g(tan alpha, kappa) = f(rho tan(alpha*)) s_y / rho,
    dg/dtan(alpha) = f'(rho tan alpha*) s_y^2 / rho^2 + f(rho tan alpha*) / (rho tan alpha*) s_x^2 / rho^2.
The open-loop rear axle of this car is nearly locked in a turn (one voltage for both motors): the inner wheel
spins at 3-4 % slip, which takes 20 % off its lateral force at 70 % of the grip; ignoring it reads as low mu.

Estimator: an extended Kalman filter over x = [beta_m [rad], mu [-]] (beta_m: the body slip the tyre model
infers, seen through the same F(s) and relaxation lag as the forces), covariance P (2 x 2) [rad^2, rad, -]:
    predict:  beta_m += dt (a_y / v - gamma)  (kinematics, filtered),  P += diag(q_beta, q_mu) dt
    update:   z = (F_f, F_r),  h(x) = (mu Phi_f, mu Phi_r),  H = dh/dx,  S = H P H^T + R,  K = P H^T S^-1,
              x += K (z - h(x)),  P = (I - K H) P   (diagonal floored, |P_12| <= sqrt(P_11 P_22) kept)
with R = diag(measurement_variance_front, measurement_variance_rear) (the RLS's force noise) plus, per axle,
(dF/dalpha)^2 slip_angle_uncertainty^2: errors in variables, the axle's own slip-angle error (steering, l gamma / v,
geometry) seen through the tyre's slope, so a linear-region axle says little about mu and a saturated one a lot.
mu is projected onto [friction_min, friction_max], beta_m onto +-0.5 rad, the variances onto [floor, initial value].
What it delivers (lateral/handover.py): the linearised per-tyre stiffness mu B C Fz / 2 (axle mean, the plant's ground
truth definition), and the secant stiffness mu Phi / (2 tan alpha) of the operating point, which is the stiffness
the observer's linear model needs to reproduce the axle force there. NominalTyre.secant_ratio gives the same
secant over the linearised stiffness for the RLS's own operating point (g / (B C tan alpha), independent of mu),
with which lateral/'s observer and eq. 30's regressor model the tyre's non-linearity inside the linear gate.
"""

from __future__ import annotations

import math

from edtsc_common.scalar import clamp

_LINEAR_LIMIT = 1e-9  # normalised slip below which the exact small-slip limit is used (as the plant's tyre.py)
_BODY_SLIP_LIMIT = 0.5  # [rad] projection bound of beta_m (29 deg: beyond any drivable body slip)


def magic_formula_peak_argument(shape: float, curvature: float) -> float:
    """u* = B x* where the MF peaks: the root of u - E (u - atan u) = tan(pi / (2 C)) (Newton; 1 < C < 2, E < 1)."""
    if not (1.0 < shape < 2.0 and curvature < 1.0):
        raise ValueError("magic formula: one interior peak needs 1 < C < 2 and E < 1")
    target = math.tan(math.pi / (2.0 * shape))
    u = target
    for _ in range(100):
        step = (u - curvature * (u - math.atan(u)) - target) / (1.0 - curvature * u * u / (1.0 + u * u))
        u -= step
        if abs(step) < 1e-15 * max(1.0, abs(u)):
            break
    return u


class NominalTyre:
    """The estimator's nominal lateral tyre shape of one axle (the plant's tyre.* keys, mirrored in
    config/estimators.yaml): B, C, E of the lateral MF and the peak slips tan(alpha*), kappa*."""

    __slots__ = ("_kappa_to_tan", "_linear_x2", "b", "c", "cornering_coefficient", "e", "peak_kappa", "peak_tan")

    def __init__(self, *, peak_slip_angle: float, shape: float, curvature: float, longitudinal_peak_slip: float):
        self.peak_tan = math.tan(peak_slip_angle)
        self.b = magic_formula_peak_argument(shape, curvature) / self.peak_tan
        self.c = shape
        self.e = curvature
        self.peak_kappa = longitudinal_peak_slip
        self.cornering_coefficient = self.b * self.c  # B C [1/rad]: dFy/dalpha at 0, per unit of mu Fz
        self._kappa_to_tan = self.peak_tan / longitudinal_peak_slip  # kappa -> its equivalent lateral slip
        self._linear_x2 = (_LINEAR_LIMIT * self.peak_tan) ** 2  # (rho tan(alpha*))^2 at rho = _LINEAR_LIMIT

    def pure(self, x: float) -> tuple[float, float]:
        """(f(x), df/dx) of the normalised pure-slip MF at lateral slip x = tan(alpha) [-]."""
        b, c, e = self.b, self.c, self.e
        bx = b * x
        atan_bx = math.atan(bx)
        phi = bx - e * (bx - atan_bx)
        angle = c * math.atan(phi)
        dphi = b * (1.0 - e) + e * b / (1.0 + bx * bx)
        return math.sin(angle), math.cos(angle) * c * dphi / (1.0 + phi * phi)

    def lateral(self, tan_alpha: float, kappa: float) -> tuple[float, float, float]:
        """(g, dg/dtan(alpha), g / tan(alpha)) of the normalised lateral force Fy / (mu Fz) under combined slip
        (module docstring); kappa = 0 gives the pure-slip curve. The last value is the secant slope [1/rad]
        (B C in the limit tan(alpha) -> 0). The MF is evaluated inline (as in :meth:`pure`): this runs three
        times per control step."""
        sy = tan_alpha / self.peak_tan
        sx = kappa / self.peak_kappa
        rho2 = sx * sx + sy * sy
        if rho2 < _LINEAR_LIMIT * _LINEAR_LIMIT:
            k = self.cornering_coefficient
            return k * tan_alpha, k, k
        x = math.sqrt(rho2) * self.peak_tan
        b, e = self.b, self.e
        bx = b * x
        phi = bx - e * (bx - math.atan(bx))
        angle = self.c * math.atan(phi)
        df = math.cos(angle) * self.c * (b * (1.0 - e) + e * b / (1.0 + bx * bx)) / (1.0 + phi * phi)
        secant = math.sin(angle) / x  # g / tan(alpha) = f(rho tan alpha*) / (rho tan alpha*)
        cos2 = sy * sy / rho2
        return secant * tan_alpha, df * cos2 + secant * (1.0 - cos2), secant

    def secant_ratio(self, tan_alpha: float, kappa: float) -> float:
        """g / (B C tan(alpha)) [-]: the lateral secant stiffness over the linearised one, under combined slip.

        With the normalised-slip method g / tan(alpha) = f(x) / x at the combined slip level
        x = rho tan(alpha*) = sqrt(tan(alpha)^2 + (kappa tan(alpha*) / kappa*)^2) (module docstring), so the ratio
        is f(x) / (B C x): one MF evaluation, even in both slips, 1 at zero slip and independent of mu (B does not
        depend on it). It is in (0, 1]: for 1 < C < 2, C atan(.) < pi keeps f > 0. Only the MF value is needed (no
        slope), hence not :meth:`lateral`: this runs three times per control step (lateral/secant.py), 0.25 us each."""
        scaled = kappa * self._kappa_to_tan
        x2 = tan_alpha * tan_alpha + scaled * scaled
        if x2 < self._linear_x2:
            return 1.0
        x = math.sqrt(x2)
        bx = self.b * x
        return math.sin(self.c * math.atan(bx - self.e * (bx - math.atan(bx)))) / (self.cornering_coefficient * x)


class FrictionEKF:
    """EKF over [beta_m [rad], mu [-]] from the axle lateral forces (module docstring). State: ``beta``, ``mu``,
    covariance ``p_bb`` [rad^2], ``p_bm`` [rad], ``p_mm`` [-]."""

    __slots__ = (
        "_dt", "_mu0", "_mu_max", "_mu_min", "_p_bb0", "_p_mm0", "_q_beta", "_q_beta_rate", "_q_mu", "_q_mu_rate",
        "_r_front", "_r_rear",
        "_var_alpha", "_var_floor", "beta", "front", "mu", "p_bb", "p_bm", "p_mm", "rear", "secant_front",
        "secant_rear",
    )

    def __init__(
        self, *, front: NominalTyre, rear: NominalTyre, initial_friction: float, initial_variance: float,
        friction_min: float, friction_max: float, body_slip_random_walk: float, friction_random_walk: float,
        measurement_variance_front: float, measurement_variance_rear: float, slip_angle_uncertainty: float,
        dt: float,
    ):
        self.front = front
        self.rear = rear
        self._mu0 = initial_friction
        self._p_mm0 = initial_variance
        self._p_bb0 = 0.01  # [rad^2] (0.1 rad)^2: the body slip of a start is unknown to within a few degrees
        self._mu_min = friction_min
        self._mu_max = friction_max
        self._q_beta_rate = body_slip_random_walk * body_slip_random_walk  # [rad^2/s]
        self._q_mu_rate = friction_random_walk * friction_random_walk  # [1/s]
        self._q_beta = self._q_beta_rate * dt  # [rad^2] per step
        self._q_mu = self._q_mu_rate * dt  # [-] per step
        self._r_front = measurement_variance_front
        self._r_rear = measurement_variance_rear
        self._var_alpha = slip_angle_uncertainty * slip_angle_uncertainty  # [rad^2]
        self._var_floor = 1e-12  # keeps P positive definite in floating point
        self._dt = dt
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The next predict's step dt [s] (a measured period): beta integrates over it and the random walks'
        variances grow by q dt; the state and P are kept."""
        if dt != self._dt:
            self._dt = dt
            self._q_beta = self._q_beta_rate * dt
            self._q_mu = self._q_mu_rate * dt

    def reset(self) -> None:
        self.beta = 0.0
        self.mu = self._mu0
        self.secant_front = self.secant_rear = 0.0
        self.p_bb = self._p_bb0
        self.p_bm = 0.0
        self.p_mm = self._p_mm0

    def predict(self, body_slip_rate: float) -> None:
        """x += dt (dbeta/dt [rad/s], 0), P += Q; the variances capped at their initial values (never blows up),
        the covariance bounded by |P_12| <= sqrt(P_11 P_22) (P stays positive semi-definite)."""
        self.beta += self._dt * body_slip_rate
        p_bb = self.p_bb + self._q_beta
        p_mm = self.p_mm + self._q_mu
        self.p_bb = p_bb = p_bb if p_bb < self._p_bb0 else self._p_bb0
        self.p_mm = p_mm = p_mm if p_mm < self._p_mm0 else self._p_mm0
        limit = math.sqrt(p_bb * p_mm)
        p_bm = self.p_bm
        if p_bm > limit:
            self.p_bm = limit
        elif p_bm < -limit:
            self.p_bm = -limit

    def hold_body_slip(self, beta: float) -> None:
        """Without an update (no excitation) beta_m follows the observer's estimate."""
        # not scalar.clamp, which passes a NaN through: here a NaN beta gives +L (min(L, beta)), as it always has
        bounded = beta if beta < _BODY_SLIP_LIMIT else _BODY_SLIP_LIMIT
        self.beta = bounded if bounded > -_BODY_SLIP_LIMIT else -_BODY_SLIP_LIMIT

    def update(
        self, force_front: float, force_rear: float, slip_front: float, slip_rear: float, load_front: float,
        load_rear_left: float, load_rear_right: float, kappa_rear_left: float, kappa_rear_right: float,
    ) -> None:
        """One EKF measurement update with z = (F_f, F_r) [N]. Also sets ``secant_front``, ``secant_rear``
        [N/rad]: mu times the model's secants at the prior beta_m.

        slip_front, slip_rear: the axles' slip angles at beta = 0 [rad] (delta - l_f gamma / v, l_r gamma / v),
        taken as tan(alpha) (the 0.2 % difference at 0.07 rad is far below the model's other errors); loads [N]
        (front axle, rear wheels); kappa: rear ISO slip ratios [-] (the free-rolling front is in pure slip).
        The model's Phi [N] is the axle force per unit of mu; its secant [N/rad] the per-tyre secant stiffness
        per unit of mu, Phi / (2 tan(alpha)) (B C Fz / 2 at tan(alpha) = 0).
        """
        mu = self.mu
        beta = self.beta
        g_f, dg_f, sec_f = self.front.lateral(slip_front - beta, 0.0)  # free-rolling front: pure slip
        tan_r = slip_rear - beta
        rear = self.rear
        g_l, dg_l, sec_l = rear.lateral(tan_r, kappa_rear_left)
        g_r, dg_r, sec_r = rear.lateral(tan_r, kappa_rear_right)
        phi_f = load_front * g_f
        phi_r = load_rear_left * g_l + load_rear_right * g_r
        # H = [[mu dPhi_f/dbeta, Phi_f], [mu dPhi_r/dbeta, Phi_r]], dalpha/dbeta = -1
        h11 = -mu * load_front * dg_f
        h21 = -mu * (load_rear_left * dg_l + load_rear_right * dg_r)
        pbb, pbm, pmm = self.p_bb, self.p_bm, self.p_mm
        # P H^T, column i = P h_i (h_i the rows of H)
        ph1b = pbb * h11 + pbm * phi_f
        ph1m = pbm * h11 + pmm * phi_f
        ph2b = pbb * h21 + pbm * phi_r
        ph2m = pbm * h21 + pmm * phi_r
        # R: the force noise plus the axle's own slip-angle error (errors in variables), mapped by dF/dalpha
        var_alpha = self._var_alpha
        s11 = h11 * ph1b + phi_f * ph1m + self._r_front + h11 * h11 * var_alpha
        s12 = h11 * ph2b + phi_f * ph2m
        s22 = h21 * ph2b + phi_r * ph2m + self._r_rear + h21 * h21 * var_alpha
        det = s11 * s22 - s12 * s12  # > 0: S = H P H^T + R with R > 0
        i11, i12, i22 = s22 / det, -s12 / det, s11 / det
        # K = P H^T S^-1 (2 x 2): rows beta, mu
        kb1 = ph1b * i11 + ph2b * i12
        kb2 = ph1b * i12 + ph2b * i22
        km1 = ph1m * i11 + ph2m * i12
        km2 = ph1m * i12 + ph2m * i22
        e1 = force_front - mu * phi_f
        e2 = force_rear - mu * phi_r
        beta += kb1 * e1 + kb2 * e2
        mu += km1 * e1 + km2 * e2
        self.beta = clamp(beta, -_BODY_SLIP_LIMIT, _BODY_SLIP_LIMIT)
        self.mu = mu = clamp(mu, self._mu_min, self._mu_max)
        # P <- P - K H P = P - K (P H^T)^T; the diagonal floored and the correlation bounded by the next predict
        floor = self._var_floor
        p_bb = pbb - kb1 * ph1b - kb2 * ph2b
        p_mm = pmm - km1 * ph1m - km2 * ph2m
        self.p_bb = p_bb if p_bb > floor else floor
        self.p_bm = pbm - kb1 * ph1m - kb2 * ph2m
        self.p_mm = p_mm if p_mm > floor else floor
        sec_r = 0.5 * (load_rear_left * sec_l + load_rear_right * sec_r)
        sec_f = 0.5 * load_front * sec_f
        self.secant_front = mu * sec_f
        self.secant_rear = mu * sec_r

"""Adaptive Luenberger observer of the body slip and the yaw rate (paper eqs 34-41, corrected in bicycle.py)."""

from __future__ import annotations

import math

from edtsc_estimators.lateral.bicycle import Matrix2, bicycle_matrices, foh_coefficients, observer_gain

__all__ = ["BodySlipObserver"]


class BodySlipObserver:
    """Adaptive Luenberger observer of x = [beta [rad], gamma [rad/s]] (eqs 34-41, corrected as in bicycle.py).

    Per step: ``set_model(front=, rear=, speed=)`` recomputes A, B, C, D and K from the current stiffnesses
    (eqs 37-41); ``predict(steering_angle=, yaw_moment=)`` returns the predicted output y^ = C x^ + D u (eq. 35);
    ``update(yaw_rate=, lateral_acceleration=)`` integrates eq. 34 over the step with the innovation y - y^.
    The first update after construction or ``reset`` starts at the observer's steady state for that step.
    Public, as FilterPy exposes its K and y: ``predicted_output`` (y^ of the last ``predict``), ``innovation``
    (y - y^ of the last ``update``: [rad/s], [m/s^2]), ``applied_input`` (u = (delta [rad], N_z [N m]) of the
    last ``predict``), ``matrices`` (A, B, C, D, K).

    Tyre relaxation (beyond the paper): ``set_model(..., relaxation=g)`` with g = 1 - exp(-dt v / sigma) lets the
    model's lateral tyre force follow its slip angles through the tyres' first-order lag sigma / v, as the real
    forces do (the RLS regressor gets the same lag, LateralEstimator). The relaxed force, F~_k = F~_k-1 + g (F_k -
    F~_k-1) with F = M (C_2 x^ + D_2 u), is the predicted a_y (eq. 35, ``predict``'s second output) and replaces
    the instantaneous one in the body-slip row of eq. 34, dbeta/dt = F_y / (M v) - gamma + k_11 e_1 + k_12 (a_y -
    F~ / M): the innovation compares the measured a_y with a force that lags as the measured one does, and the
    kinematics dbeta/dt = a_y / v - gamma stay exact. The yaw-rate row keeps the paper's instantaneous model and
    innovation: relaxing its tyre moment too puts the lag pole v / sigma (12 1/s at 3 m/s) inside the fast yaw-rate
    loop (lambda_2 = -50 1/s), which is then unstable below ~5 m/s (eigenvalues of the 4-state error dynamics up
    to +250 1/s over 3-35 m/s; seen as a 7 deg body-slip oscillation at 4 m/s on the track). With the body-slip row
    alone the error dynamics' slowest eigenvalue is -5.2 1/s over 3-35 m/s and stiffnesses 0.3-4x nominal
    (-6 +- 4.9j at 3 m/s). g = 1 (the default) is the paper's observer, bit for bit.
    Why: an instantaneous-force model reads the lagging measured a_y of a turn-in as less lateral force for the
    same slip angles, i.e. as a larger body slip (docs/ESTIMATOR_ACCURACY.md: +7 % of beta in the closed-loop
    track's turn-ins); the RLS, which learns from transients, reads that bias as too stiff a tyre.
    """

    __slots__ = (
        "_a", "_ay_instant", "_b", "_c", "_d", "_dt", "_foh_slip", "_foh_yaw", "_k", "_relaxation",
        "_relaxed_start", "_w_prev", "applied_input", "innovation", "lf", "lr", "mass", "pole_slip",
        "pole_yaw_rate", "predicted_output", "slip", "speed", "yaw_inertia", "yaw_rate",
    )

    def __init__(
        self, *, mass: float, yaw_inertia: float, lf: float, lr: float, pole_slip: float, pole_yaw_rate: float,
        dt: float,
    ):
        if not (pole_slip < 0.0 and pole_yaw_rate < 0.0):
            raise ValueError("observer poles must be negative")
        self.mass = mass
        self.yaw_inertia = yaw_inertia
        self.lf = lf
        self.lr = lr
        self.pole_slip = pole_slip
        self.pole_yaw_rate = pole_yaw_rate
        self._dt = dt
        self._foh_slip = foh_coefficients(pole_slip, dt)
        self._foh_yaw = foh_coefficients(pole_yaw_rate, dt)
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The next update's step dt [s] (a measured period): the first-order-hold coefficients of eq. 34 over
        that step (exact for w linear between the two samples whatever their spacing); the state kept."""
        if dt != self._dt:
            self._dt = dt
            self._foh_slip = foh_coefficients(self.pole_slip, dt)
            self._foh_yaw = foh_coefficients(self.pole_yaw_rate, dt)

    def reset(self) -> None:
        self.slip = 0.0
        self.yaw_rate = 0.0
        self.speed = 0.0
        self._w_prev: tuple[float, float] | None = None
        self.applied_input = (0.0, 0.0)
        self.predicted_output = (0.0, 0.0)
        self.innovation = (0.0, 0.0)
        self._a = self._b = self._c = self._d = self._k = ((0.0, 0.0), (0.0, 0.0))
        self._relaxation = 1.0  # [-] share of a step's force change the relaxed tyre force follows
        self._ay_instant = 0.0  # [m/s^2] the instantaneous (unrelaxed) lateral tyre force over M
        self._relaxed_start = True  # the relaxed force restarts at the instantaneous one

    @property
    def matrices(self) -> dict[str, Matrix2]:
        """The current A, B, C, D, K (for tests and diagnostics)."""
        return {"A": self._a, "B": self._b, "C": self._c, "D": self._d, "K": self._k}

    def set_model(self, *, front: float, rear: float, speed: float, relaxation: float = 1.0) -> None:
        """A, B, C, D, K for per-tyre stiffnesses [N/rad] at speed [m/s] (> 0, the caller guards v -> 0);
        relaxation [-] in (0, 1]: the tyre lag's per-step gain 1 - exp(-dt v / sigma) (class docstring)."""
        self.speed = speed
        self._relaxation = relaxation
        self._a, self._b, self._c, self._d = bicycle_matrices(
            front=front, rear=rear, speed=speed, mass=self.mass, yaw_inertia=self.yaw_inertia, lf=self.lf, lr=self.lr
        )
        self._k = observer_gain(a=self._a, speed=speed, pole_slip=self.pole_slip, pole_yaw_rate=self.pole_yaw_rate)

    def predict(self, *, steering_angle: float, yaw_moment: float) -> tuple[float, float]:
        """y^ = C x^ + D u (eq. 35): predicted (gamma [rad/s], a_y [m/s^2])."""
        self.applied_input = (steering_angle, yaw_moment)
        (c11, c12), (c21, c22) = self._c
        d21 = self._d[1][0]
        beta = self.slip
        gamma = self.yaw_rate
        self._ay_instant = ay = c21 * beta + c22 * gamma + d21 * steering_angle  # lateral tyre force / M [m/s^2]
        g = self._relaxation
        if g < 1.0:  # through the tyres' relaxation lag (class docstring)
            if self._relaxed_start:
                self._relaxed_start = False
            else:
                relaxed = self.predicted_output[1]
                ay = relaxed + g * (ay - relaxed)
        else:
            self._relaxed_start = True
        self.predicted_output = (c11 * beta + c12 * gamma, ay)
        return self.predicted_output

    def update(self, *, yaw_rate: float, lateral_acceleration: float) -> tuple[float, float]:
        """Integrate eq. 34 over one step with the measurement y = (gamma, a_y); returns (beta^, gamma^)."""
        (a11, a12), (a21, a22) = self._a
        (b11, _), (b21, b22) = self._b
        (k11, k12), (k21, k22) = self._k
        delta, n_z = self.applied_input
        e1 = yaw_rate - self.predicted_output[0]
        e2 = lateral_acceleration - self.predicted_output[1]
        self.innovation = (e1, e2)
        beta = self.slip
        gamma = self.yaw_rate
        # eq. 34 right-hand side minus the diagonal closed loop (exact identity: w = (B - K D) u + K y)
        if self._relaxation < 1.0:  # the body-slip row on the relaxed tyre force (class docstring)
            w1 = self.predicted_output[1] / self.speed - gamma + k11 * e1 + k12 * e2 - self.pole_slip * beta
            e2 = lateral_acceleration - self._ay_instant  # the yaw-rate row as in the paper
        else:
            w1 = a11 * beta + a12 * gamma + b11 * delta + k11 * e1 + k12 * e2 - self.pole_slip * beta
        w2 = a21 * beta + a22 * gamma + b21 * delta + b22 * n_z + k21 * e1 + k22 * e2 - self.pole_yaw_rate * gamma
        w_prev = self._w_prev
        if w_prev is None:  # start at the steady state of this step: 0 = lambda x + w
            self.slip = -w1 / self.pole_slip
            self.yaw_rate = -w2 / self.pole_yaw_rate
        else:
            phi, g1, g2 = self._foh_slip
            self.slip = phi * beta + g1 * w_prev[0] + g2 * w1
            phi, g1, g2 = self._foh_yaw
            self.yaw_rate = phi * gamma + g1 * w_prev[1] + g2 * w2
        self._w_prev = (w1, w2)
        return self.slip, self.yaw_rate

    def set_kinematic(self, *, steering_angle: float, yaw_rate: float, wheelbase: float) -> None:
        """Low-speed guard: beta = atan(l_r tan(delta) / L) (no tyre slip), gamma^ = measured gamma; the next
        update restarts from this state."""
        self.slip = math.atan(self.lr * math.tan(steering_angle) / wheelbase)
        self.yaw_rate = yaw_rate
        self._w_prev = (-self.pole_slip * self.slip, -self.pole_yaw_rate * yaw_rate)  # as if at rest in this state
        self._relaxed_start = True


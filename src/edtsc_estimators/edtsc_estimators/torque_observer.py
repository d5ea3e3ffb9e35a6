"""Motor reaction-torque observer (paper eqs 5-15) and the traction estimate built on it (eqs 16-20).

Motor velocity dynamics (eq. 1; SI units, at the motor shaft):
    J domega_m/dt = K_t I - K_f omega_m - T_L,   T_L = F_c sign(omega_m) + T_R        (eq. 4)
with J = J_m + G^2 J_w (project decision, eq. 3 erratum: omega_w = G omega_m, so the wheel inertia seen at the
motor is G^2 J_w) and the reaction torque of the driven tyre T_R = G r F_x (F_x its longitudinal force, r = d/2).

Paper erratum, eq. 5: printed with +K_fn omega_m; eqs 1, 11 and 13 all have -K_fn omega_m (friction opposes
the motion), which is used.

Disturbance observer (eqs 11-13), per rear motor: T_D = K_tn I - K_fn omega_m - J_n domega_m/dt is improper, so
it is low-passed by the Q-filter Q(s) = omega_c/(s + omega_c) (eq. 12). Because s Q(s) = omega_c (1 - Q(s)),
the derivative never has to be formed:
    T_D^ = Q[K_tn I + (J_n omega_c - K_fn) omega_m] - J_n omega_c omega_m                 (eq. 13)
Eq. 15, T_R^ = T_D^ - F_c, with the sign of the Coulomb friction following the speed (eq. 4 as the project
reads it): F_c sign(omega_m), with sign regularised to tanh(omega_m / omega_eps): near standstill the friction is
static and of unknown value, and a smooth sign keeps the estimate continuous (the plant's own regularisation).
The Coulomb term is subtracted *inside* the Q-filter,
    T_R^ = Q[K_tn I + (J_n omega_c - K_fn) omega_m - F_c tanh(omega_m/omega_eps)] - J_n omega_c omega_m,
which equals eq. 15 while the sign holds and, when the speed changes sign, gives Q[T_R] instead of a spurious
F_c step lasting 1/omega_c. T_D^ = T_R^ + F_c tanh(.) is reported as ``disturbance_torque`` (eq. 14).
Discretisation: Tustin (filters.py), exact for the steady state and for constant acceleration.

Drive force: F_x^ = T_R^ / (G r). Slip ratio and speed: slip_estimator.py. The speed integration of eq. 16 uses
the same T_R before the Q-filter, in momentum form: sum_i [K_tn I - K_fn omega_m - F_c tanh(.)]_i / (G r) as the
force and -J_n sum_i (omega_m,i,k - omega_m,i,k-1) / (G r M_eq) as an exact speed increment per step (integrating
the filtered T_R^ would lag the speed by dF / (omega_c M) after every torque step).
"""

from __future__ import annotations

import math

from edtsc_common.errors import ParameterError
from edtsc_common.scalar import clamp
from edtsc_common.signals import DriverInput, ImuReading, LateralEstimate, MotorFeedback, TractionEstimate, WheelSpeeds
from edtsc_estimators.filters import DelayLine, FirstOrderLowPass
from edtsc_estimators.front_axle import FrontAxleSpeed
from edtsc_estimators.params import TorqueObserverParams
from edtsc_estimators.slip_estimator import VehicleSpeedObserver, resistance_from_coefficients, slip_ratio


class DisturbanceObserver:
    """Reaction-torque observer of one motor (eqs 11-15). Inputs per step: current I [A], shaft speed omega_m
    [rad/s]. Output: T_R^ [N m] at the motor shaft, + = resisting forward motion (i.e. the tyre pushes forward).

    State: the Q-filter's last input and output [N m] (filters.FirstOrderLowPass). The first update starts the
    filter at its steady state (zero acceleration assumed), so there is no start-up transient.
    """

    __slots__ = ("_coulomb", "_filter", "_inv_band", "_jwc", "_kf", "_kt", "disturbance_torque", "static")

    def __init__(
        self,
        *,
        inertia: float,
        torque_constant: float,
        viscous_friction: float,
        coulomb_friction: float,
        coulomb_speed_band: float,
        cutoff: float,
        dt: float,
    ):
        self._kt = torque_constant
        self._jwc = inertia * cutoff  # J_n omega_c [N m s/rad]
        self._kf = viscous_friction
        self._coulomb = coulomb_friction
        self._inv_band = 1.0 / coulomb_speed_band
        self._filter = FirstOrderLowPass(cutoff=cutoff, dt=dt)
        self.disturbance_torque = 0.0
        self.static = 0.0  # [N m] the last update's static_torque

    def reset(self) -> None:
        self._filter.reset()
        self.disturbance_torque = 0.0
        self.static = 0.0

    def set_dt(self, dt: float) -> None:
        """The Q-filter's step [s] for the next update (eq. 12; the J_n omega_c omega cancellation is per step
        exact whatever the step, filters.py)."""
        self._filter.set_dt(dt)

    def coulomb_torque(self, speed: float) -> float:
        """F_c tanh(omega_m / omega_eps) [N m]."""
        return self._coulomb * math.tanh(speed * self._inv_band)

    def static_torque(self, current: float, speed: float) -> float:
        """K_tn I - K_fn omega_m - F_c tanh(omega_m / omega_eps) [N m]: eq. 11 without its J_n domega_m/dt term."""
        return self._kt * current - self._kf * speed - self.coulomb_torque(speed)

    def update(self, current: float, speed: float) -> float:
        """T_R^ [N m] of this step; also sets ``static`` (eq. 11 without J_n domega/dt) and ``disturbance_torque``."""
        coulomb = self._coulomb * math.tanh(speed * self._inv_band)
        jw = self._jwc * speed
        static = self._kt * current - self._kf * speed - coulomb
        self.static = static
        reaction = self._filter.update(static + jw) - jw
        self.disturbance_torque = reaction + coulomb
        return reaction


class TorqueObserver:
    """Traction estimate of the two rear wheels, once per control step (dt [s], 5 ms).

    ``step(feedback, wheels, imu, driver, lateral)`` uses: motor currents and shaft speeds (both motors), the
    front wheel speeds, the yaw rate and a_x, the driver's steering command, and the lateral estimate of the
    previous control step (body slip and road friction; None when there is none, e.g. the first step). Per motor,
    T_R^ (DisturbanceObserver) and F_x^ = T_R^/(G r); the body speed V from eq. 16 fused toward the front wheels'
    v_x (front_axle.FrontAxleSpeed: axle geometry and front tyre slip; slip_estimator.VehicleSpeedObserver,
    gated off while the two front wheels disagree by more than ``front_mismatch_limit`` beyond the yaw-rate
    difference gamma t, i.e. while one of them is not rolling free); each rear wheel's slip by eq. 19 against its
    own ground speed V -/+ gamma t / 2. The lateral estimate is 5 ms old by construction (the two estimators run
    side by side on the same step's measurements); body slip and friction change little in 5 ms. A non-finite or
    invalid lateral estimate is ignored (the no-rear-slip kinematics and mu = 1 stand in), as is every lateral
    estimate with ``lateral_input`` false.
    Below ``front_wheel_dead_band`` the wheel-speed encoders report 0 (no tooth edge within their time-out):
    two zero front readings only bound the speed to [0, dead band] and the fusion corrects toward that interval.

    Non-finite or missing inputs: nothing is updated, the last good estimate is returned with valid=False
    (zeros with valid=False if there never was one). Finite inputs large enough to overflow the arithmetic do the
    same and restart the observer; the speed and bias states are bounded by ``max_speed`` and
    ``max_acceleration_bias``.
    """

    def __init__(self, params: TorqueObserverParams, *, dt: float = 0.005):
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt: must be a positive finite time step, got {dt!r}")
        self.params = params
        self.dt = dt
        p = params
        kwargs = dict(
            inertia=p.nominal_inertia,
            torque_constant=p.nominal_torque_constant,
            viscous_friction=p.nominal_viscous_friction,
            coulomb_friction=p.nominal_coulomb_friction,
            coulomb_speed_band=p.coulomb_speed_band,
            cutoff=p.q_filter_cutoff,
            dt=dt,
        )
        self.left = DisturbanceObserver(**kwargs)
        self.right = DisturbanceObserver(**kwargs)
        self.speed_observer = VehicleSpeedObserver(bandwidth=p.speed_observer_bandwidth, dt=dt)
        cg_to_rear_axle = p.wheelbase - p.cg_to_front_axle
        if not cg_to_rear_axle > 0.0:
            raise ParameterError(f"torque_observer.cg_to_front_axle: must be < torque_observer.wheelbase "
                                 f"({p.wheelbase!r}), got {p.cg_to_front_axle!r}")
        self.front_axle = FrontAxleSpeed(
            wheel_radius=p.wheel_radius, cg_to_front_axle=p.cg_to_front_axle, wheelbase=p.wheelbase,
            rolling_resistance_coefficient=p.rolling_resistance_coefficient, wheel_inertia=p.front_wheel_inertia,
            wheel_load=0.5 * p.vehicle_mass * p.gravity * cg_to_rear_axle / p.wheelbase,  # static, per wheel
            lateral_peak_slip_angle=p.front_tyre_lateral_peak_slip_angle,
            longitudinal_peak_slip=p.front_tyre_longitudinal_peak_slip,
            longitudinal_shape=p.front_tyre_longitudinal_shape,
            longitudinal_curvature=p.front_tyre_longitudinal_curvature,
        )
        # the road-wheel angle behind a step's wheel speeds: the command of steering_delay_steps steps earlier
        self._steering_delay = DelayLine(p.steering_delay_steps)
        self._force_per_torque = 1.0 / (p.gear_ratio * p.wheel_radius)  # F_x = T_R / (G r)
        self._wheel_per_motor = p.gear_ratio * p.wheel_radius  # V_w = r G omega_m
        self._inv_mass = 1.0 / (p.vehicle_mass + 2.0 * p.front_wheel_inertia / p.wheel_radius**2)  # 1 / M_eq
        self._aero = 0.5 * p.air_density * p.drag_area
        self._rolling = p.rolling_resistance_coefficient * p.vehicle_mass * p.gravity
        self.front_wheels_reliable = False
        self.front_speed = math.nan
        self.lateral_rejected = False  # this step's lateral estimate was unusable (the fallback ran instead)
        # J_n / (G r M_eq) [m/s per rad/s of motor speed]: the speed share of the rotors' and rear wheels' momentum
        self._inertia_per_mass = p.nominal_inertia * self._force_per_torque * self._inv_mass
        self._previous_speed_l = self._previous_speed_r = 0.0
        self._last: TractionEstimate | None = None

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next :meth:`step`: a measured period (``sync.policy latest``, the stamps' difference,
        bounded) instead of the configured one. The Q-filters (eq. 12) and the speed observer (eq. 16) integrate
        over it; their state is kept. Equal to the current step: nothing changes (lockstep never calls it)."""
        if dt != self.dt:
            if not (dt > 0.0 and math.isfinite(dt)):
                raise ValueError(f"dt: must be a positive finite time step, got {dt!r}")
            self.dt = dt
            self.left.set_dt(dt)
            self.right.set_dt(dt)
            self.speed_observer.set_dt(dt)

    def reset(self) -> None:
        self.left.reset()
        self.right.reset()
        self.speed_observer.reset()
        self.front_wheels_reliable = False
        self.front_speed = math.nan
        self.lateral_rejected = False
        self._steering_delay.reset()
        self._last = None

    def _held(self) -> TractionEstimate:
        last = self._last
        if last is None:
            return TractionEstimate(reaction_torque_left=0.0, reaction_torque_right=0.0, drive_force_left=0.0,
                                    drive_force_right=0.0, slip_ratio_left=0.0, slip_ratio_right=0.0,
                                    vehicle_speed=0.0, valid=False)
        return TractionEstimate(
            reaction_torque_left=last.reaction_torque_left, reaction_torque_right=last.reaction_torque_right,
            drive_force_left=last.drive_force_left, drive_force_right=last.drive_force_right,
            slip_ratio_left=last.slip_ratio_left, slip_ratio_right=last.slip_ratio_right,
            vehicle_speed=last.vehicle_speed, valid=False,
        )

    def step(
        self, feedback: MotorFeedback, wheels: WheelSpeeds, imu: ImuReading, driver: DriverInput,
        lateral: LateralEstimate | None = None,
    ) -> TractionEstimate:
        """One control step of the traction estimate (class docstring).

        Parameters
        ----------
        feedback : MotorFeedback
            Rear motor currents I [A] and shaft speeds omega_m [rad/s], left and right (eqs 11-15).
        wheels : WheelSpeeds
            Wheel angular speeds [rad/s]; the two front ones give the body speed correction (front_axle.py).
        imu : ImuReading
            Yaw rate gamma [rad/s] (REP 103: + counter-clockwise seen from above) and a_x [m/s^2].
        driver : DriverInput
            The steering command delta [rad] (delayed by ``steering_delay_steps`` to the road-wheel angle).
        lateral : LateralEstimate or None
            The lateral estimate of the previous step: body slip beta [rad] and road friction mu [-] for the
            front-axle speed reference; None (first step, or ``lateral_input`` false) or unusable: beta unknown,
            mu = 1 (``lateral_rejected`` says which).

        Returns
        -------
        TractionEstimate
            Per rear wheel the reaction torque T_R^ [N m] (eqs 13, 15), drive force F_x^ = T_R^/(G r) [N] and
            slip ratio lambda = (V_w - V)/V_w [-] (eq. 19, against the wheel's own ground speed V -/+ gamma t/2),
            and the body speed V [m/s] (eq. 16 fused with the front axle); valid=False with the last good values
            on non-finite inputs (nothing is updated then).
        """
        inputs = _finite_inputs(feedback, wheels, imu, driver)
        if inputs is None:
            return self._held()
        current_l, current_r, speed_l, speed_r, front_l, front_r, yaw_rate, ax, steering = inputs
        tan_body_slip, friction = self._lateral_inputs(lateral)
        steering = self._steering_delay.push(steering)

        torque_l = self.left.update(current_l, speed_l)  # eqs 13, 15
        torque_r = self.right.update(current_r, speed_r)
        force_l = torque_l * self._force_per_torque
        force_r = torque_r * self._force_per_torque
        speed = self._update_speed(speed_l, speed_r, front_l, front_r, yaw_rate, ax, steering, tan_body_slip,
                                   friction)

        half_track_yaw = 0.5 * self.params.track_width * yaw_rate
        floor = self.params.slip_speed_floor
        slip_l = slip_ratio(self._wheel_per_motor * speed_l, speed - half_track_yaw, floor=floor)  # eq. 19
        slip_r = slip_ratio(self._wheel_per_motor * speed_r, speed + half_track_yaw, floor=floor)
        if not math.isfinite(torque_l + torque_r + force_l + force_r + slip_l + slip_r + speed):
            # finite inputs so large that the arithmetic overflowed: start afresh, report the last good estimate
            last = self._last
            self.reset()
            self._last = last
            return self._held()
        estimate = TractionEstimate(reaction_torque_left=torque_l, reaction_torque_right=torque_r,
                                    drive_force_left=force_l, drive_force_right=force_r, slip_ratio_left=slip_l,
                                    slip_ratio_right=slip_r, vehicle_speed=speed, valid=True)
        self._last = estimate
        return estimate

    def _update_speed(self, speed_l: float, speed_r: float, front_l: float, front_r: float, yaw_rate: float,
                      ax: float, steering: float, tan_body_slip: float | None, friction: float) -> float:
        """Body speed V [m/s] of this step: eq. 16 predicted from the motors, corrected toward the front axle.

        Motor speeds [rad/s], front wheel speeds [rad/s], yaw rate [rad/s], a_x [m/s^2], road-wheel angle [rad],
        tan(beta) or None, mu [-]. Sets ``front_wheels_reliable`` and ``front_speed``; bounds the observer states.
        """
        p = self.params
        observer = self.speed_observer
        mismatch = p.wheel_radius * (front_r - front_l) - yaw_rate * p.track_width
        reliable = -p.front_mismatch_limit <= mismatch <= p.front_mismatch_limit
        self.front_wheels_reliable = reliable
        self.front_speed = math.nan  # the front axle's v_x [m/s] of this step's correction; NaN: no correction
        front = dict(front_left=front_l, front_right=front_r, steering_angle=steering, yaw_rate=yaw_rate,
                     longitudinal_acceleration=ax, tan_body_slip=tan_body_slip, friction=friction)
        if not observer.initialised:
            v_front = self.front_axle.speed(speed_estimate=0.5 * p.wheel_radius * (front_l + front_r), **front)
            observer.initialise(max(v_front, 0.0))
        else:
            self._predict_speed(speed_l, speed_r)
            if front_l == 0.0 and front_r == 0.0:
                # both encoders in their dead band: the measurement is the interval 0 <= v < dead band; correct
                # only toward its nearest edge (a speed inside it is consistent with the reading)
                dead_band = p.front_wheel_dead_band
                if observer.speed > dead_band:
                    observer.update(dead_band)
                elif observer.speed < 0.0:
                    observer.update(0.0)
            elif reliable:
                # v_x from the front axle, its slip angle from the prior speed (front_axle.py)
                measured = self.front_axle.speed(speed_estimate=observer.speed, **front)
                self.front_speed = measured
                observer.update(measured)
        # physical bounds on the integrator states: inconsistent inputs (a front-wheel fault and a current-sensor
        # fault at once) must not wind them up without limit
        limit = p.max_speed
        observer.speed = speed = clamp(observer.speed, -limit, limit)
        limit = p.max_acceleration_bias
        observer.bias = clamp(observer.bias, -limit, limit)
        self._previous_speed_l = speed_l
        self._previous_speed_r = speed_r
        return speed

    def _predict_speed(self, speed_l: float, speed_r: float) -> None:
        """Eq. 16, M_eq dV/dt = F_d - F_dr, driven by the reaction torque of eq. 11 *before* the Q-filter, in
        momentum form (motor speeds [rad/s]).

        The Q-filter makes eq. 11 proper for a pointwise estimate, but eq. 16 integrates T_R, and the integral of
        -J_n domega_m/dt is simply -J_n (omega_m,k - omega_m,k-1). Integrating the filtered T_R^ instead lags the
        speed by (1/omega_c) dF/M after each torque step: 0.03 m/s at a launch, a slip error of 0.03 at 1 m/s.
        """
        observer = self.speed_observer
        static_force = (self.left.static + self.right.static) * self._force_per_torque
        resistance = resistance_from_coefficients(
            observer.speed, aero=self._aero, rolling=self._rolling, speed_band=self.params.resistance_speed_band
        )
        motor_speed_change = speed_l - self._previous_speed_l + speed_r - self._previous_speed_r
        inertia_impulse = self._inertia_per_mass * motor_speed_change
        observer.predict((static_force - resistance) * self._inv_mass, speed_increment=-inertia_impulse)

    def _lateral_inputs(self, lateral: LateralEstimate | None) -> tuple[float | None, float]:
        """(tan(beta) or None, mu) from the previous step's lateral estimate; (None, 1) without a usable one.
        Sets ``lateral_rejected``: a lateral estimate was given (and is to be used) but is invalid or absurd."""
        self.lateral_rejected = False
        if lateral is None or not self.params.lateral_input:
            return None, 1.0
        try:
            beta = lateral.body_slip_angle
            friction = lateral.road_friction
            usable = lateral.valid and abs(beta) < 1.0 and 0.0 < friction < 10.0  # also rejects NaN
        except (AttributeError, TypeError):
            usable = False
        if not usable:
            self.lateral_rejected = True
            return None, 1.0
        return math.tan(beta), friction


def _finite_inputs(feedback: MotorFeedback, wheels: WheelSpeeds, imu: ImuReading, driver: DriverInput
                   ) -> tuple[float, ...] | None:
    """(I_l, I_r [A], omega_m,l, omega_m,r [rad/s], omega_fl, omega_fr [rad/s], gamma [rad/s], a_x [m/s^2],
    delta [rad]), or None if one is non-finite or missing."""
    try:
        values = (feedback.current_left, feedback.current_right, feedback.speed_left, feedback.speed_right,
                  wheels.front_left, wheels.front_right, imu.yaw_rate, imu.ax, driver.steering_angle)
        c_l, c_r, s_l, s_r, f_l, f_r, gamma, ax, delta = values
        # a sum is non-finite iff a term is (inf - inf = nan); only absurd magnitudes near 1e308 overflow
        finite = math.isfinite(c_l + c_r + s_l + s_r + f_l + f_r + gamma + ax + delta)
    except (AttributeError, TypeError):
        return None
    return values if finite else None

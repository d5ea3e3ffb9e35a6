"""The lateral estimator of one vehicle: cornering stiffnesses (RLS, eqs 26-33) and body slip (observer, eqs 34-41)
once per control step, orchestrating the parts of this package.

Each part has one job (its module docstring says why and what it extends):
- bicycle.py: the linear bicycle model (eqs 21-23, 36) and the observer gain (eq. 41 replacement);
- observer.py: the body-slip observer (eqs 34-35), with the tyres' relaxation lag in its body-slip row;
- rls.py: the stiffness RLS (eqs 31-33); regression.py: its signals (eqs 26-30) through F(s);
- gate.py: when the RLS learns (excitation, linear tyre region, settling);
- loads.py: the axle loads (theta is the stiffness at static load); secant.py: the nominal tyre's secant ratio;
- handover.py: the road-friction EKF beyond the linear region and its hand-over with the RLS;
- offsets.py: the gyro and lateral-accelerometer offsets; the steering command is delayed by the control step it
  waits for (filters.DelayLine).
Measurement history: docs/ESTIMATOR_ACCURACY.md; the parameters' reasons: config/estimators.yaml.
"""

from __future__ import annotations

import math

from edtsc_common.signals import DriverInput, ImuReading, LateralEstimate, MotorFeedback, WheelSpeeds
from edtsc_estimators.filters import DelayLine
from edtsc_estimators.friction import FrictionEKF, NominalTyre
from edtsc_estimators.lateral.gate import ExcitationGate, rear_slip_ratios
from edtsc_estimators.lateral.handover import FrictionHandover
from edtsc_estimators.lateral.loads import AxleLoads
from edtsc_estimators.lateral.observer import BodySlipObserver
from edtsc_estimators.lateral.offsets import SensorOffsets
from edtsc_estimators.lateral.regression import RegressionSignals
from edtsc_estimators.lateral.rls import CorneringStiffnessRLS
from edtsc_estimators.lateral.secant import SecantRatios
from edtsc_estimators.params import LateralEstimatorParams
from edtsc_estimators.speed import vehicle_speed_from_wheels

__all__ = ["LateralEstimator"]


def _finite_inputs(imu: ImuReading, driver: DriverInput, wheels: WheelSpeeds, feedback: MotorFeedback) -> bool:
    """Every reading the step uses is a finite number (a missing field or a non-number counts as not finite)."""
    try:
        return math.isfinite(
            imu.yaw_rate + imu.ay + imu.ax + driver.steering_angle + feedback.current_left + feedback.current_right
            + wheels.front_left + wheels.front_right + wheels.rear_left + wheels.rear_right
        )
    except (AttributeError, TypeError):
        return False


class LateralEstimator:
    """Cornering stiffnesses and body slip angle, once per control step (dt [s], 5 ms).

    ``step(imu, driver, wheels, feedback)`` uses: yaw rate and a_y (IMU), the steering angle (driver), the two
    front wheel speeds (speed.vehicle_speed_from_wheels with the kinematic turn correction), the two motor
    currents (N_z = (t/2)(F_RR - F_RL), F = K_t I/(G r); the right wheel is at -y, so forward force on the right
    turns the car about +z). Order within a step: the observer runs with the stiffnesses of the previous step
    and gives beta^_k; the regressor uses beta^_k; the RLS then gives theta_k.

    Below ``min_speed`` the bicycle model is singular (1/v) and the tyres carry no information: the RLS is gated
    off and the observer holds the kinematic body slip atan(l_r tan(delta)/L) with gamma^ = measured gamma.
    After the first step and after each such low-speed phase the RLS also waits until the filters and the
    observer have settled (gate.py). Non-finite or missing inputs: nothing is updated, the last good estimate is
    returned with valid=False. Public state after a step: ``speed`` [m/s], ``yaw_moment`` [N m],
    ``applied_steering`` [rad] (the delayed command the measurements answer to), the parts (``rls``,
    ``observer``, ``signals``, ``gate``, ``loads``, ``offsets``, ``handover``) and their figures below.
    """

    def __init__(self, params: LateralEstimatorParams, *, dt: float = 0.005):
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt: must be a positive finite time step, got {dt!r}")
        p = params
        self.params = params
        self.dt = dt
        self.wheelbase = p.cg_to_front_axle + p.cg_to_rear_axle
        self._yaw_moment_per_amp = 0.5 * p.track_width * p.torque_constant / (p.gear_ratio * p.wheel_radius)
        self.rls = CorneringStiffnessRLS(
            initial_front=p.initial_stiffness_front, initial_rear=p.initial_stiffness_rear,
            initial_variance=p.initial_variance, measurement_variance_front=p.measurement_variance_front,
            measurement_variance_rear=p.measurement_variance_rear, forgetting_factor=p.forgetting_factor,
            variance_min=p.variance_min, variance_max=p.variance_max, stiffness_min=p.stiffness_min,
            stiffness_max=p.stiffness_max,
        )
        self.observer = BodySlipObserver(
            mass=p.vehicle_mass, yaw_inertia=p.yaw_inertia, lf=p.cg_to_front_axle, lr=p.cg_to_rear_axle,
            pole_slip=p.observer_pole_slip, pole_yaw_rate=p.observer_pole_yaw_rate, dt=dt,
        )
        cutoff = p.regressor_filter_cutoff
        self.signals = RegressionSignals(p, dt=dt)
        self.loads = AxleLoads(p, cutoff=cutoff, dt=dt)
        self.tyre_front = NominalTyre(
            peak_slip_angle=p.tyre_front_lateral_peak_slip_angle, shape=p.tyre_front_lateral_shape,
            curvature=p.tyre_front_lateral_curvature, longitudinal_peak_slip=p.tyre_longitudinal_peak_slip,
        )
        self.tyre_rear = NominalTyre(
            peak_slip_angle=p.tyre_rear_lateral_peak_slip_angle, shape=p.tyre_rear_lateral_shape,
            curvature=p.tyre_rear_lateral_curvature, longitudinal_peak_slip=p.tyre_longitudinal_peak_slip,
        )
        self.secant = SecantRatios(front=self.tyre_front, rear=self.tyre_rear, loads=self.loads)
        self.handover = FrictionHandover(p, front=self.tyre_front, rear=self.tyre_rear, loads=self.loads,
                                         cutoff=cutoff, dt=dt)
        self.gate = ExcitationGate(p, dt=dt)
        self.offsets = SensorOffsets(p, dt=dt)
        # the road-wheel angle behind a step's measurements: the driver's command delta_k acts from t_k on (the
        # plant holds it over [t_k, t_k+1)), so the car measured at t_k answers to an earlier command
        self._steering_delay = DelayLine(p.steering_delay_steps)
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next :meth:`step`: a measured period (``sync.policy latest``, bounded) instead of
        the configured one. F(s) (eq. 30) in the regression signals, the loads and the hand-over, the observer's
        first-order hold (eq. 34), the friction EKF's prediction, the offsets' gain and the tyre relaxation's
        per-step gain integrate over it; every state is kept. The RLS (eqs 31-33) is per sample, not per time,
        and the gate's settling wait stays counted in steps (gate.py). Equal to the current step: nothing changes
        (lockstep never calls it)."""
        if dt != self.dt:
            if not (dt > 0.0 and math.isfinite(dt)):
                raise ValueError(f"dt: must be a positive finite time step, got {dt!r}")
            self.dt = dt
            for part in (self.observer, self.signals, self.loads, self.handover, self.offsets):
                part.set_dt(dt)

    def reset(self) -> None:
        """Back to the state of a new estimator (the run state lives here and in the parts' reset only)."""
        for part in (self.rls, self.observer, self.signals, self.loads, self.handover, self.gate, self.offsets,
                     self._steering_delay):
            part.reset()
        self._secant_ratio_front = self._secant_ratio_rear = 1.0  # nominal secant / linear stiffness [-]
        self.applied_steering = 0.0
        self.yaw_moment = 0.0
        self.speed = 0.0
        self._last: LateralEstimate | None = None

    # Read-only views of the parts' state, one property each (as FilterPy exposes a filter's K and y): the callers
    # (the node's status, api/estimation.py, the tests) read them without reaching into the parts.
    @property
    def friction(self) -> FrictionEKF:
        """The road-friction EKF (friction.py) of the hand-over (handover.py)."""
        return self.handover.ekf

    @property
    def friction_authority(self) -> bool:
        """The friction path has authority: the observer's next step runs on its secant stiffnesses."""
        return self.handover.authority

    @property
    def yaw_rate_offset(self) -> float:
        """The learnt gyro offset [rad/s] (offsets.py)."""
        return self.offsets.yaw_rate

    @property
    def lateral_acceleration_offset(self) -> float:
        """The learnt lateral-accelerometer offset [m/s^2] (offsets.py)."""
        return self.offsets.lateral_acceleration

    @property
    def load_factor_front(self) -> float:
        """The front axle's load over its static value [-] (loads.py)."""
        return self.loads.factor_front

    @property
    def load_factor_rear(self) -> float:
        """The rear axle's load over its static value [-] (loads.py)."""
        return self.loads.factor_rear

    def _relaxation_gain(self, speed: float) -> float:
        """1 - exp(-dt v / sigma): one step of the first-order relaxation lag sigma / v of the tyre forces."""
        sigma = self.params.relaxation_length
        if sigma <= 0.0:
            return 1.0
        return 1.0 - math.exp(-self.dt * speed / sigma)

    def step(
        self, imu: ImuReading, driver: DriverInput, wheels: WheelSpeeds, feedback: MotorFeedback
    ) -> LateralEstimate:
        """One control step: the body slip (eqs 34-41) with the previous step's stiffnesses, then the RLS
        (eqs 26-33) and the friction path.

        Parameters
        ----------
        imu : ImuReading
            yaw rate gamma [rad/s] and a_y [m/s^2] (the observer's y, eq. 36), a_x [m/s^2] (the axle loads).
        driver : DriverInput
            the steering command delta [rad] of this step (applied one step later, eq. 36's u_1).
        wheels : WheelSpeeds
            the four wheel speeds [rad/s]: the front ones give v [m/s], the rear ones the rear slip ratios.
        feedback : MotorFeedback
            the two motor currents [A]: N_z = (t / 2) K_t (I_R - I_L) / (G r) [N m] (eq. 36's u_2, eq. 22).

        Returns
        -------
        LateralEstimate
            beta^ [rad], gamma^ [rad/s], C_f, C_r per tyre at the current load [N/rad] and their variances
            [(N/rad)^2] (eqs 31-33), whether the RLS updated, the road friction mu [-] and its variance; with
            ``valid`` False and the last good figures when an input is not finite.
        """
        if not _finite_inputs(imu, driver, wheels, feedback):
            return self._held()
        p = self.params
        speed = vehicle_speed_from_wheels(wheels, wheel_radius=p.wheel_radius, yaw_rate=imu.yaw_rate,
                                          wheelbase=self.wheelbase)
        self.applied_steering = delta = self._steering_delay.push(driver.steering_angle)
        signals = self.signals
        yaw_rate, ay = self.offsets.compensate(imu.yaw_rate, imu.ay, delta, signals.lateral_acceleration.output,
                                               signals.yaw_rate.output)
        self.speed = speed
        self.yaw_moment = yaw_moment = self._yaw_moment_per_amp * (feedback.current_right - feedback.current_left)
        load_f, load_r = self.loads.update(speed, imu.ax)
        stiffness_f = self.rls.front * load_f  # [N/rad] at the current load
        stiffness_r = self.rls.rear * load_r
        moving = speed >= p.min_speed
        v = speed if moving else p.min_speed
        relax = self._relaxation_gain(v)  # the tyres' force lag sigma / v, in the observer and the regressor
        beta = self._observe(moving, speed, delta, yaw_rate, ay, yaw_moment, stiffness_f, stiffness_r, relax)
        updated = self._learn(wheels, beta, delta, yaw_rate, ay, yaw_moment, speed, v, relax, load_f, load_r,
                              stiffness_f, stiffness_r)
        return self._estimate(load_f, load_r, updated)

    def _observe(self, moving: bool, speed: float, delta: float, yaw_rate: float, ay: float, yaw_moment: float,
                 stiffness_f: float, stiffness_r: float, relax: float) -> float:
        """The observer's step (eqs 34-35) on this step's model; returns beta^_k [rad]."""
        observer = self.observer
        gate = self.gate
        if not moving:
            gate.steps_since_start = 0
            observer.set_kinematic(steering_angle=delta, yaw_rate=yaw_rate, wheelbase=self.wheelbase)
            return observer.slip
        handover = self.handover
        if handover.authority:  # beyond the linear region: the secant stiffnesses of the operating point
            observer.set_model(front=handover.secant_front, rear=handover.secant_rear, speed=speed,
                               relaxation=relax)
            # A linear model of saturated tyres, at the friction path's lagged operating point: when the car
            # unwinds from the limit it no longer fits, and the body-slip error it leaves decays with lambda_1
            # only. The RLS, regressing on beta^, waits the settling time of a start (gate.py) after the last step
            # on this model.
            gate.steps_since_secant_model = 0
        else:
            # C times the nominal tyre's secant/linear ratio at the last step's slip (secant.py): the force the
            # tyre gives at that slip, not the linear C alpha
            observer.set_model(front=stiffness_f * self._secant_ratio_front,
                               rear=stiffness_r * self._secant_ratio_rear, speed=speed, relaxation=relax)
        observer.predict(steering_angle=delta, yaw_moment=yaw_moment)
        beta, _ = observer.update(yaw_rate=yaw_rate, lateral_acceleration=ay)
        gate.steps_since_start += 1
        gate.steps_since_secant_model += 1
        return beta

    def _learn(self, wheels: WheelSpeeds, beta: float, delta: float, yaw_rate: float, ay: float, yaw_moment: float,
               speed: float, v: float, relax: float, load_f: float, load_r: float, stiffness_f: float,
               stiffness_r: float) -> bool:
        """The regression signals (eqs 26-30), the gated RLS update (eqs 31-33) and the friction path; returns
        whether the RLS updated."""
        p = self.params
        signals = self.signals
        ay_f, gamma_dot_f, nz_f = signals.measurements(ay, yaw_rate, yaw_moment)
        cos_delta = math.cos(delta)
        signals.relax_regressors(beta, delta, yaw_rate, v, cos_delta, relax)
        kappa_left, kappa_right = rear_slip_ratios(
            wheels.rear_left, wheels.rear_right, speed=speed, yaw_rate=yaw_rate, track_width=p.track_width,
            wheel_radius=p.wheel_radius, floor=p.min_speed)
        # the secant ratios at this step's slip angles (beta^_k): the regressors', and the observer's next step's
        # (it relaxes its force, not its slip angles; one evaluation serves both)
        lf_gamma = p.cg_to_front_axle * yaw_rate / v
        ratio_f, ratio_r = self.secant.ratios(delta - beta - lf_gamma, p.cg_to_rear_axle * yaw_rate / v - beta,
                                              ay_f, load_r, kappa_left, kappa_right)
        self._secant_ratio_front = ratio_f
        self._secant_ratio_rear = ratio_r
        xi_f, xi_r = signals.regressors(load_f, ratio_f, load_r, ratio_r)
        force_f, force_r = signals.axle_forces(ay_f, gamma_dot_f, nz_f)
        high = 2.0 * p.linear_slip_angle
        excited = self.gate.excited(ay_f)
        beyond_linear = abs(force_f) > high * stiffness_f or abs(force_r) > high * stiffness_r
        gate_f, gate_r = self.gate.axles(
            excited=excited, gamma_dot_f=gamma_dot_f, xi_f=xi_f, xi_r=xi_r, force_f=force_f, force_r=force_r,
            stiffness_f=stiffness_f, stiffness_r=stiffness_r, load_f=load_f, load_r=load_r,
            rear_left=wheels.rear_left, rear_right=wheels.rear_right, speed=speed, yaw_rate=yaw_rate)
        updated = gate_f or gate_r
        if updated:
            self.rls.predict(front=gate_f, rear=gate_r)
            self.rls.update(force_front=force_f, force_rear=force_r, regressor_front=xi_f, regressor_rear=xi_r,
                            front=gate_f, rear=gate_r)
        self.handover.step(  # the front force in the wheel frame
            self.rls, excited, beta, delta, yaw_rate, v, ay_f, signals.yaw_rate.output, force_f / cos_delta,
            force_r, load_f, load_r, kappa_left, kappa_right, relax, beyond_linear, gamma_dot_f)
        return updated

    def _estimate(self, load_f: float, load_r: float, updated: bool) -> LateralEstimate:
        """This step's estimate, or on an arithmetic overflow a restart and the last good estimate."""
        rls, observer, friction, handover = self.rls, self.observer, self.handover.ekf, self.handover
        estimate = LateralEstimate(
            observer.slip, observer.yaw_rate, rls.front * load_f, rls.rear * load_r,
            rls.variance_front * load_f * load_f, rls.variance_rear * load_r * load_r, updated, True,
            friction.mu, friction.p_mm, self.offsets.yaw_rate,
        )
        if not math.isfinite(estimate.body_slip_angle + estimate.yaw_rate + estimate.cornering_stiffness_front
                             + estimate.cornering_stiffness_rear + estimate.cornering_stiffness_front_variance
                             + estimate.cornering_stiffness_rear_variance + friction.mu + friction.beta
                             + friction.p_mm + handover.secant_front + handover.secant_rear + self.offsets.yaw_rate):
            # finite inputs so large that the arithmetic overflowed: restart, report the last good estimate
            last = self._last
            self.reset()
            self._last = last
            return self._held()
        self._last = estimate
        return estimate

    def _held(self) -> LateralEstimate:
        last = self._last
        if last is None:
            rls = self.rls
            friction = self.handover.ekf
            return LateralEstimate(0.0, 0.0, rls.front, rls.rear, rls.variance_front, rls.variance_rear, False, False,
                                   friction.mu, friction.p_mm, self.offsets.yaw_rate)
        return LateralEstimate(
            last.body_slip_angle, last.yaw_rate, last.cornering_stiffness_front, last.cornering_stiffness_rear,
            last.cornering_stiffness_front_variance, last.cornering_stiffness_rear_variance, False, False,
            last.road_friction, last.road_friction_variance, last.yaw_rate_offset,
        )

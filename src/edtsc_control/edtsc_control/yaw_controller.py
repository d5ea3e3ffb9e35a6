"""Direct yaw-moment control: reference yaw model (eqs 24-25) and the yaw-rate PI with N_t compensation (eq. 23).

Per 5 ms step (paper Fig. 5a, label TSC):

1. v [m/s] by ``speed_source``: ``traction_estimate`` (default), the torque observer's body speed
   (``TractionEstimate.vehicle_speed``: eq. 16 fused with the front-axle geometry and the lateral estimate's
   body slip, ``edtsc_estimators.front_axle``); ``front_wheels`` (the paper preset), the free-rolling front
   wheels (``edtsc_common.kinematics.vehicle_speed_from_wheels``, with the no-rear-slip correction for the front
   axle's sideways velocity, L gamma). Either falls back to the other while it is unusable (an invalid or
   non-finite estimate, a non-finite wheel speed). Beyond the paper (it does not say where v comes from): the
   wheel kinematics miss the rear slip angle, v_y + l_f gamma = L gamma - v alpha_r, and read v 0.5-1.2 % low
   in a hairpin; through L + K v^2 that was most of the reference's error on ``track`` and ``skidpad``
   (config/control.yaml's source, docs/ESTIMATOR_ACCURACY.md).
2. K [s^2/m] from the estimated per-tyre cornering stiffnesses C_f, C_r (eq. 25), bounded below by
   -L / v_crit^2 (``critical_speed_min``) so that L + K v^2 stays positive.
3. gamma_des = v delta / (L + K v^2) (eq. 24), bounded by the friction limit |gamma_des| <= mu g / v with the
   assumed ``friction_coefficient`` (standard ESC practice; the paper has no mu estimator).
4. gamma_err = gamma - gamma_des (eq. 45). gamma by ``yaw_rate_source``: ``offset_compensated`` (default), the
   IMU yaw rate minus the gyro zero offset that the lateral estimator learns on the straights
   (``LateralEstimate.yaw_rate_offset``, edtsc_estimators/lateral/offsets.py); ``imu`` (the paper preset), the
   raw reading. Beyond the paper (it takes gamma as measured): a loop with integral action drives the *measured*
   rate onto gamma_des, so a gyro bias b leaves the true rate b off the reference; the sensor model's 0.002 rad/s
   is 17 % of dlc100's baseline error (docs/CONTROL_DESIGN.md, section 5). A non-finite offset is not applied.
   ``observer_blend`` (beyond the paper): the offset-compensated rate gamma_c blended with the body-slip
   observer's model-based gamma^ (``LateralEstimate.yaw_rate``, eqs 34-35), gamma = gamma_c + w (gamma^ -
   gamma_c), w = w_0 clamp((a_end - |a_y|) / (a_end - a_start), 0, 1) on the measured lateral acceleration
   (``observer_blend_weight`` w_0, ``observer_blend_lateral_acceleration_start`` / ``_end``). Why: gamma^ has a
   third less noise than the gyro and no lag in the tyres' linear range (dlc100: 0.0021 against 0.0031 rad/s
   RMS of error), and the loop's gain at speed is noise-limited; but at the limit the linear model's
   yaw-acceleration error biases it (+0.018 rad/s in the track's 0.8 g corners), so the weight falls to the
   gyro there. An invalid or non-finite gamma^, or a non-finite a_y, gives gamma_c (docs/CONTROL_DESIGN.md,
   section 15).
5. N_z = w N_t - K_p gamma_err - K_i S, with N_t of eq. 23 from the estimated beta, C_f, C_r and the measured
   gamma (w = ``lateral_moment_compensation``, 1 in the paper) and S = integral of gamma_err dt (backward Euler,
   S_k = S_k-1 + gamma_err,k dt). With w = 1 eq. 22 (I dgamma/dt = N_z - N_t) becomes I dgamma/dt = -K_p gamma_err
   - K_i S: the yaw rate follows the reference through the PI alone.
   Sign: gamma_err > 0 (too much counter-clockwise yaw) gives N_z < 0 (a clockwise moment).
6. |N_z| <= ``max_yaw_moment``; anti-windup by clamping: in a step where integrating would push the output
   beyond the limit, S advances only as far as the value that puts N_z exactly on the limit (never backwards),
   so under sustained saturation S rests at (w N_t - K_p gamma_err -+ N_max) / K_i and the output leaves the
   limit as soon as the error eases; also |K_i S| <= ``max_yaw_moment``.

Below ``min_speed`` N_z = 0 and S is reset (1/v in eq. 23, no yaw control needed at walking pace); the
reference and error are still reported. A non-finite IMU or steering input, or no finite speed (traction
estimate and front wheels both unusable), holds the last output and is counted in :attr:`rejected_inputs`;
non-finite or out-of-range estimates fall back to the last good (or the nominal) stiffnesses and body slip angle.
"""

from __future__ import annotations

import math

from edtsc_common.kinematics import vehicle_speed_from_wheels
from edtsc_common.scalar import clamp
from edtsc_common.signals import (
    DriverInput,
    ImuReading,
    LateralEstimate,
    TractionEstimate,
    WheelSpeeds,
    YawControl,
)
from edtsc_control.params import ControlParams
from edtsc_control.reference import (
    friction_limited_yaw_rate,
    lateral_tyre_moment,
    stability_factor,
    steady_state_yaw_rate,
)

# Floor of the eq. 24 denominator L + K v^2, as a fraction of L. With K >= -L / v_crit^2 it binds only beyond
# v_crit / sqrt(2) (42 m/s with the defaults, the motors' top speed); it keeps the reference finite and of the
# steering's sign even there, and the friction bound then limits it anyway.
_MIN_DENOMINATOR_FRACTION = 0.5


class YawController:
    """The yaw-rate reference and PI of one vehicle (state: the integral S [rad] and the last good estimates)."""

    def __init__(self, params: ControlParams, *, dt: float = 0.005) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        self.params = params
        self.dt = dt
        vehicle, yaw = params.vehicle, params.yaw_controller
        # Copied into attributes once: step() runs every 5 ms (the same pattern as the slip PID and the integrator).
        self._mass = vehicle.mass
        self._lf = vehicle.cg_to_front_axle
        self._lr = vehicle.cg_to_rear_axle
        self._wheelbase = vehicle.wheelbase
        self._wheel_radius = vehicle.wheel_radius
        self._kp = yaw.proportional_gain
        self._ki = yaw.integral_gain
        self._max_moment = yaw.max_yaw_moment
        self._compensation = yaw.lateral_moment_compensation
        self._mu = yaw.friction_coefficient
        self._min_speed = yaw.min_speed
        self._speed_from_traction = yaw.speed_source == "traction_estimate"
        self._compensate_gyro_offset = yaw.yaw_rate_source in ("offset_compensated", "observer_blend")
        self._blend_weight = yaw.observer_blend_weight if yaw.yaw_rate_source == "observer_blend" else 0.0
        self._blend_end = yaw.observer_blend_lateral_acceleration_end
        self._blend_span = yaw.observer_blend_lateral_acceleration_end - yaw.observer_blend_lateral_acceleration_start
        self._min_stability_factor = -self._wheelbase / yaw.critical_speed_min**2
        self._c_min = yaw.cornering_stiffness_min
        self._c_max = yaw.cornering_stiffness_max
        self._integral_limit = self._max_moment / self._ki if self._ki > 0.0 else math.inf
        self.rejected_inputs = 0  # steps whose IMU, steering or wheel input was non-finite (output held)
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next :meth:`step`: a measured period (``sync.policy latest``, bounded) instead of
        the configured one; the integral S advances by gamma_err dt over it (backward Euler), S kept."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite time step, got {dt!r}")
        self.dt = dt

    def reset(self) -> None:
        """Back to the initial state: zero integral, nominal stiffnesses, zero body slip, zero output."""
        yaw = self.params.yaw_controller
        self.integral = 0.0  # S [rad], integral of gamma_err dt
        self.cornering_stiffness_front = yaw.nominal_cornering_stiffness_front  # last good C_f [N/rad]
        self.cornering_stiffness_rear = yaw.nominal_cornering_stiffness_rear  # last good C_r [N/rad]
        self.body_slip_angle = 0.0  # last good beta [rad]
        self.last = YawControl(yaw_rate_reference=0.0, yaw_rate_error=0.0, yaw_moment=0.0)

    def reference(self, speed: float, steering_angle: float) -> float:
        """gamma_des [rad/s] (eqs 24-25 and the friction bound) with the current stiffness estimates."""
        k = stability_factor(
            mass=self._mass, wheelbase=self._wheelbase, cg_to_front_axle=self._lf, cg_to_rear_axle=self._lr,
            cornering_stiffness_front=self.cornering_stiffness_front,
            cornering_stiffness_rear=self.cornering_stiffness_rear,
        )
        k = self._min_stability_factor if self._min_stability_factor > k else k  # max(k, floor)
        gamma_des = steady_state_yaw_rate(speed, steering_angle, wheelbase=self._wheelbase, stability_factor=k,
                                          min_denominator=_MIN_DENOMINATOR_FRACTION * self._wheelbase)
        bound = friction_limited_yaw_rate(speed, friction_coefficient=self._mu)
        return clamp(gamma_des, -bound, bound)

    def _accept_estimates(self, lateral: LateralEstimate) -> None:
        c_f, c_r = lateral.cornering_stiffness_front, lateral.cornering_stiffness_rear
        if math.isfinite(c_f) and math.isfinite(c_r):
            self.cornering_stiffness_front = clamp(c_f, self._c_min, self._c_max)
            self.cornering_stiffness_rear = clamp(c_r, self._c_min, self._c_max)
        if math.isfinite(lateral.body_slip_angle):
            self.body_slip_angle = lateral.body_slip_angle

    def speed(self, traction: TractionEstimate, wheels: WheelSpeeds, yaw_rate: float) -> float:
        """v [m/s] of step 1: from ``speed_source``, else from the other source (NaN if neither is usable)."""
        traction_usable = traction.valid and math.isfinite(traction.vehicle_speed)
        wheels_usable = math.isfinite(wheels.front_left) and math.isfinite(wheels.front_right)
        if traction_usable and (self._speed_from_traction or not wheels_usable):
            return traction.vehicle_speed
        if wheels_usable:
            return vehicle_speed_from_wheels(wheels, wheel_radius=self._wheel_radius, yaw_rate=yaw_rate,
                                             wheelbase=self._wheelbase)
        return math.nan

    def measured_yaw_rate(self, imu: ImuReading, lateral: LateralEstimate) -> float:
        """gamma [rad/s] of eqs 23 and 45 by ``yaw_rate_source`` (step 4 of the module docstring)."""
        gamma = imu.yaw_rate
        if self._compensate_gyro_offset and math.isfinite(lateral.yaw_rate_offset):
            gamma -= lateral.yaw_rate_offset
        if self._blend_weight > 0.0 and lateral.valid and math.isfinite(lateral.yaw_rate) and math.isfinite(imu.ay):
            weight = self._blend_weight * clamp((self._blend_end - abs(imu.ay)) / self._blend_span, 0.0, 1.0)
            gamma += weight * (lateral.yaw_rate - gamma)
        return gamma

    def step(self, imu: ImuReading, driver: DriverInput, wheels: WheelSpeeds, lateral: LateralEstimate,
             traction: TractionEstimate) -> YawControl:
        """One control step of the direct yaw-moment control (paper Fig. 5a; steps 1-6 of the module docstring).

        Parameters
        ----------
        imu : ImuReading
            ``yaw_rate`` gamma [rad/s] about +z (REP 103), less ``lateral.yaw_rate_offset`` with
            ``yaw_rate_source`` ``offset_compensated``; ``ay`` [m/s^2] schedules ``observer_blend``; ``ax`` is not used.
        driver : DriverInput
            ``steering_angle`` delta [rad], road-wheel angle, + to the left.
        wheels : WheelSpeeds
            ``front_left``, ``front_right`` [rad/s], the free-rolling wheels: v [m/s] while the traction
            estimate is unusable (:func:`edtsc_common.kinematics.vehicle_speed_from_wheels`).
        lateral : LateralEstimate
            The lateral estimator's beta [rad] and per-tyre C_f, C_r [N/rad] for eq. 25's K and eq. 23's N_t;
            invalid or non-finite values fall back to the last good (or nominal) ones. Its gyro offset
            ``yaw_rate_offset`` [rad/s] (step 4).
        traction : TractionEstimate
            ``vehicle_speed`` v [m/s] of the torque observer (same step), used when ``valid`` and finite.

        Returns
        -------
        YawControl
            ``yaw_rate_reference`` gamma_des [rad/s] (eq. 24 with eq. 25's K, friction-bounded),
            ``yaw_rate_error`` gamma - gamma_des [rad/s] (eq. 45) and ``yaw_moment`` N_z [N m] about +z (the PI
            with eq. 23's compensation, |N_z| <= ``max_yaw_moment``); the last output again for a non-finite
            input (counted in :attr:`rejected_inputs`).
        """
        gamma = self.measured_yaw_rate(imu, lateral)
        delta = driver.steering_angle
        speed = self.speed(traction, wheels, gamma) if math.isfinite(gamma) else math.nan
        if not (math.isfinite(speed) and math.isfinite(delta)):
            self.rejected_inputs += 1
            return self.last
        self._accept_estimates(lateral)
        gamma_des = self.reference(speed, delta)
        error = gamma - gamma_des  # eq. 45
        if abs(speed) < self._min_speed:
            self.integral = 0.0
            moment = 0.0
        else:
            n_t = lateral_tyre_moment(
                body_slip_angle=self.body_slip_angle, yaw_rate=gamma, steering_angle=delta, speed=speed,
                cornering_stiffness_front=self.cornering_stiffness_front,
                cornering_stiffness_rear=self.cornering_stiffness_rear,
                cg_to_front_axle=self._lf, cg_to_rear_axle=self._lr,
            )
            feedforward = self._compensation * n_t  # eq. 23 compensation
            proportional = feedforward - self._kp * error
            candidate = clamp(self.integral + error * self.dt, -self._integral_limit, self._integral_limit)
            unsaturated = proportional - self._ki * candidate
            if unsaturated > self._max_moment and error < 0.0:  # integration would push further into saturation:
                # advance S only up to the value that puts N_z on the limit (never backwards)
                self.integral = min((proportional - self._max_moment) / self._ki, self.integral)
            elif unsaturated < -self._max_moment and error > 0.0:
                self.integral = max((proportional + self._max_moment) / self._ki, self.integral)
            else:
                self.integral = candidate
            moment = proportional - self._ki * self.integral
            moment = clamp(moment, -self._max_moment, self._max_moment)
        self.last = YawControl(yaw_rate_reference=gamma_des, yaw_rate_error=error, yaw_moment=moment)
        return self.last

"""Driver model: path following (steering) and speed tracking (accelerator pedal -> motor voltage demand).

The paper (section V-A) drives its track and double-lane-change runs with "an adaptive driver model" fed with
curvature-distance data; it gives no equations. Paper gap, resolved here as follows.

Lateral: a preview driver on the true state, as a human looking at the road: curvature feed-forward plus a
pure-pursuit feedback of the previewed error.
  preview distance   L_p = clip(T_p v, L_p,min, L_p,max)                          [m] (adaptive: scheduled with speed)
  preview point      P = path(s + L_p); (l_x, l_y) its coordinates in the frame of the aim direction
                     chi = psi + clip(beta, +-beta_max) (velocity direction while cornering, body heading in a
                     slide), and (l_x0, l_y0) those in the frame of the path tangent at s
  demanded curvature kappa_d = kappa_path(s + v T_ff) + 2 l_y / (l_x^2 + l_y^2) - 2 l_y0 / (l_x0^2 + l_y0^2) [1/m]
                     (the path's own curvature read v T_ff ahead to cover the lags, plus the pure-pursuit arc's
                     curvature minus what that arc would be for a car exactly on the path: error feedback only.
                     On a circle the car follows exactly, the two pursuit terms cancel and kappa_d = 1/R)
  steering           delta_d = (L + K_us v^2) kappa_d                              [rad] (steady-state bicycle
                     model, L wheelbase, K_us the driver's internal understeer gradient [rad s^2/m]), kept
                     within +-alpha_max of the front axle's velocity direction atan((v_y + l_f gamma) / v_x), so
                     that the front tyres are not steered past their grip
  neuromuscular lag  tau_s d delta / dt = delta_d - delta, with a rate and an angle limit.
Adaptation: like a human learning the car, the driver updates K_us online from what the car does,
K_meas = (delta / kappa - L) / v^2 with kappa = gamma / v (steady-state path curvature of the CG), low-pass
filtered with time constant tau_K, only while cornering is quasi-steady and linear (speed, curvature, lateral
acceleration and steering-rate gates) and clipped to [K_min, K_max]. On a circle this removes the steady
lateral offset a wrong K_us would leave.

The lead T_ff (``driver.feedforward_adaptation``): ``fixed`` keeps ``driver.feedforward_time`` for the whole run;
``adaptive`` learns it as a human learns a car's timing (driver_lead.py has the equations):
  T_ff = clip(tau_s + tau_hat + T_0, T_min, T_max)
with tau_s the driver's own neuromuscular lag (known to it), tau_hat the car's lag from the steering rate to the rate
of the CG's path curvature (gamma + d beta/dt) / v, estimated online by a normalised running cross-correlation, and
T_0 a fixed part chosen on the baseline car. The lead starts at ``feedforward_time`` and is re-timed only where the
path's curvature is constant over every read point s + v [T_min, T_max], so that re-timing never moves the
feed-forward itself. Paper gap: the paper's "adaptive driver model" has no equations; the project's study found
that the best fixed lead is the car's (0.08 s for the passive car, 0.055 s with the FIS at 40 km/h, 0.15 s at
100 km/h: docs/CONTROL_DESIGN.md sections 10-11), so a driver that judges the controller fairly adapts it. Only
from what the driver sees (steering, true motion), never from the controller or its mode.

Steering reaches the plant only through DriverInput.steering_angle, which already contains the driver's
neuromuscular lag and limits: the plant applies it directly as the front road-wheel angle (no second actuator
lag). An open-loop steering override (sine with dwell) replaces the lateral driver from its trigger distance on,
as the standard's steering robot does: applied exactly, without lag.

Longitudinal (decided for the project): a PI on the speed error produces the pedal position
throttle in [0, 1] (conditional-integration anti-windup), read as a torque demand realised as voltage above the
back-EMF, the steady state of paper eq. (2) (L dI/dt = 0 => I = (V - K_b omega_m) / R):
  voltage_demand = K_b * mean(measured rear motor speeds) + throttle * R * I_max,   clipped to [0, V_supply]
so throttle 0 is coasting (zero current) and throttle 1 asks for I_max (K_b = pole_pairs * K_E, motor.yaml).
The throttle policy of a scenario may force full throttle (split-mu launch) or lift off for good at a path
distance (double lane change: at the path start after reaching the test speed; sine with dwell: at the start
of the steering manoeuvre).
At lift-off the pedal goes from its position u_0 at that moment to 0 linearly over ``pedal_release_time`` T_r,
u = u_0 max(0, 1 - (t - t_lift) / T_r), or in one step with T_r = 0 (the default: every baseline of the project
was measured with it). Paper gap: the paper gives no pedal dynamics. A step is a harder disturbance than a human
foot: on dlc100 the lift-off comes in the first turn-in, and in one step it takes the rear drive force away
within the motors' L/R, so the yaw rate falls by ~0.04 rad/s in 50 ms. A slower release makes that baseline
worse and halves the FIS's peak error, but barely moves its RMS error (docs/CONTROL_DESIGN.md section 13).
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from edtsc_common.errors import ParameterError, ScenarioError
from edtsc_common.params import ParamGroup, spec
from edtsc_common.scalar import clamp
from edtsc_common.signals import DriverInput
from edtsc_plant.driver_lead import LeadAdaptationParams, LeadEstimator

if TYPE_CHECKING:
    from edtsc_plant.paths import ReferencePath

THROTTLE_MODES = ("track", "full")


@dataclass(frozen=True)
class DriverParams(ParamGroup):
    """config/driver.yaml, prefix ``driver``."""

    preview_time: float = spec("s", gt=0.0)  # T_p
    preview_distance_min: float = spec("m", gt=0.0)
    preview_distance_max: float = spec("m", gt=0.0)
    feedforward_time: float = spec("s", ge=0.0)  # T_ff: the curvature feed-forward looks v T_ff ahead
    feedforward_adaptation: str = spec("-", choices=("fixed", "adaptive"))  # adaptive: T_ff from driver_lead.py
    feedforward_min_lag: float = spec("s", le=0.0)  # -N dt
    feedforward_max_lag: float = spec("s", gt=0.0)  # J dt
    feedforward_lag_memory: float = spec("s", gt=0.0)  # tau_R
    feedforward_lead_offset: float = spec("s")  # T_0
    feedforward_time_min: float = spec("s", ge=0.0)  # T_min
    feedforward_time_max: float = spec("s", gt=0.0)  # T_max
    feedforward_min_excitation: float = spec("rad/s", ge=0.0)  # u_min
    feedforward_min_correlation: float = spec("-", ge=0.0, le=1.0)  # rho_min
    feedforward_adaptation_time_constant: float = spec("s", ge=0.0)  # tau_T; 0 = the estimate at once
    feedforward_retime_curvature: float = spec("1/m", ge=0.0)  # kappa_tol
    understeer_gradient: float = spec("rad s^2/m")  # K_us at the start of a run
    understeer_gradient_min: float = spec("rad s^2/m")
    understeer_gradient_max: float = spec("rad s^2/m")
    adaptation_time_constant: float = spec("s", gt=0.0)  # tau_K
    adaptation_min_speed: float = spec("m/s", gt=0.0)
    adaptation_min_curvature: float = spec("1/m", gt=0.0)
    adaptation_max_lateral_acceleration: float = spec("m/s^2", gt=0.0)
    adaptation_max_steering_rate: float = spec("rad/s", gt=0.0)
    steering_time_constant: float = spec("s", ge=0.0)  # tau_s; 0 = no lag
    max_steering_angle: float = spec("rad", gt=0.0, le=1.0)
    max_steering_rate: float = spec("rad/s", gt=0.0)
    max_front_slip_angle: float = spec("rad", gt=0.0)  # the driver steers the front tyres no further than this
    low_speed: float = spec("m/s", gt=0.0)  # below it the course angle is taken as the yaw angle
    max_course_slip: float = spec("rad", ge=0.0)  # largest body slip angle the aim takes into account
    speed_kp: float = spec("s/m", ge=0.0)  # throttle per m/s of speed error
    speed_ki: float = spec("1/m", ge=0.0)  # throttle per m of integrated speed error
    max_current: float = spec("A", gt=0.0)  # I_max: the pedal's full scale
    pedal_release_time: float = spec("s", ge=0.0)  # T_r: lift-off takes the pedal to 0 linearly; 0 = in one step


class SpeedProfile:
    """Target speed [m/s] against path distance [m], linear between points, held beyond the ends."""

    __slots__ = ("_s", "_v")

    def __init__(self, distance: Sequence[float], speed: Sequence[float]) -> None:
        s = [float(v) for v in distance]
        v = [float(x) for x in speed]
        if not s or len(s) != len(v) or any(b <= a for a, b in itertools.pairwise(s)):
            raise ScenarioError("speed profile: distances must be strictly increasing, one speed each")
        if not all(math.isfinite(x) and x >= 0.0 for x in (*s, *v)):
            raise ScenarioError("speed profile: values must be finite, speeds >= 0")
        self._s, self._v = s, v

    @classmethod
    def constant(cls, speed: float) -> SpeedProfile:
        return cls([0.0], [speed])

    @property
    def points(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return tuple(self._s), tuple(self._v)

    def __call__(self, s: float) -> float:
        ss, vv = self._s, self._v
        if s <= ss[0]:
            return vv[0]
        if s >= ss[-1]:
            return vv[-1]
        j = bisect.bisect_right(ss, s) - 1
        f = (s - ss[j]) / (ss[j + 1] - ss[j])
        return vv[j] + f * (vv[j + 1] - vv[j])


@dataclass(frozen=True)
class ThrottlePolicy:
    """How the driver works the pedal: ``track`` the speed profile with the PI, or ``full`` throttle; from path
    distance ``lift_off_distance`` [m] on the pedal is released (throttle 0, coasting) for the rest of the run."""

    mode: str = "track"
    lift_off_distance: float = math.inf

    def __post_init__(self) -> None:
        if self.mode not in THROTTLE_MODES:
            raise ScenarioError(f"throttle policy: mode must be one of {', '.join(THROTTLE_MODES)}, got {self.mode!r}")


@dataclass(frozen=True)
class SineWithDwell:
    """FMVSS 126 S7.9 / UN R140 sine-with-dwell steering input, as a front road-wheel angle [rad].

    delta(tau) = A sin(2 pi f tau) for tau in [0, 3/(4f)), held at its second peak -A for ``dwell`` [s], then
    A sin(2 pi f (tau - dwell)) until tau = 1/f + dwell, then 0; tau = time since the trigger. A > 0 steers left
    first (the standard's counter-clockwise series). The manoeuvre starts when the CG passes ``start_distance``.
    """

    amplitude: float  # [rad] A, signed
    frequency: float = 0.7  # [Hz]
    dwell: float = 0.5  # [s]
    start_distance: float = 0.0  # [m] path distance that triggers the manoeuvre

    @property
    def duration(self) -> float:
        """[s] from trigger to the end of the steering input."""
        return 1.0 / self.frequency + self.dwell

    def angle(self, tau: float) -> float:
        if tau <= 0.0:
            return 0.0
        w = 2.0 * math.pi * self.frequency
        t_peak = 0.75 / self.frequency
        if tau < t_peak:
            return self.amplitude * math.sin(w * tau)
        if tau < t_peak + self.dwell:
            return -self.amplitude
        if tau < self.duration:
            return self.amplitude * math.sin(w * (tau - self.dwell))
        return 0.0


class Driver:
    """The driver of one run. Call :meth:`step` once per control period with the true state.

    After each step, ``progress`` [m] and ``lateral_error`` [m, + = left of the path] give the CG's path
    coordinates (the plant's ground truth ``distance`` and ``path_lateral_error``), ``understeer_gradient`` the
    adapted K_us, and ``valid`` is False if this step's inputs were non-finite (the last output is held).
    """

    def __init__(self, params: DriverParams, *, path: ReferencePath, speed_profile: SpeedProfile,
                 throttle_policy: ThrottlePolicy, steering_override: SineWithDwell | None = None,
                 wheelbase: float, back_emf_constant: float, motor_resistance: float, supply_voltage: float,
                 cg_to_front_axle: float | None = None, dt: float = 0.005, initial_distance: float = 0.0) -> None:
        if params.preview_distance_max < params.preview_distance_min:
            raise ParameterError("driver.preview_distance_max: must be >= driver.preview_distance_min")
        if not params.understeer_gradient_min <= params.understeer_gradient <= params.understeer_gradient_max:
            raise ParameterError("driver.understeer_gradient: must lie within [understeer_gradient_min, "
                                 "understeer_gradient_max]")
        self.params = params
        self.path = path
        self.speed_profile = speed_profile
        self.throttle_policy = throttle_policy
        self.steering_override = steering_override
        self.wheelbase = float(wheelbase)  # L [m]
        # l_f [m] for the front slip angle; without it the Table III share l_f / L = 0.54 is assumed
        self.cg_to_front_axle = float(cg_to_front_axle) if cg_to_front_axle is not None else 0.54 * self.wheelbase
        self.back_emf_constant = float(back_emf_constant)  # K_b [V s/rad], mechanical
        self.motor_resistance = float(motor_resistance)  # R [ohm]
        self.supply_voltage = float(supply_voltage)  # [V]
        self.dt = float(dt)  # [s]
        tau = params.steering_time_constant
        self._lag = 1.0 if tau <= 0.0 else 1.0 - math.exp(-self.dt / tau)  # exact first-order discretisation
        self.progress = float(initial_distance)
        self.lateral_error = 0.0
        self.heading_error = 0.0
        self.understeer_gradient = params.understeer_gradient
        self.lead_estimator = self._lead_estimator(params) if params.feedforward_adaptation == "adaptive" else None
        self.feedforward_time = params.feedforward_time  # T_ff,d [s], adapted by lead_estimator if there is one
        self.valid = True
        self.lifted = False
        self.override_start_time: float | None = None
        self._steer = 0.0
        self._integral = 0.0  # [m] integral of the speed error
        self._release_from, self._release_steps = 0.0, 0  # the pedal at lift-off [-], steps since it
        self._last = DriverInput(steering_angle=0.0, throttle=0.0, voltage_demand=0.0)

    def _lead_estimator(self, p: DriverParams) -> LeadEstimator:
        if p.feedforward_time_max < p.feedforward_time_min:
            raise ParameterError("driver.feedforward_time_max: must be >= driver.feedforward_time_min")
        return LeadEstimator(LeadAdaptationParams(
            initial_lead=p.feedforward_time, min_lag=p.feedforward_min_lag, max_lag=p.feedforward_max_lag,
            memory=p.feedforward_lag_memory, offset=p.feedforward_lead_offset, driver_lag=p.steering_time_constant,
            lead_min=p.feedforward_time_min, lead_max=p.feedforward_time_max,
            min_excitation=p.feedforward_min_excitation, min_correlation=p.feedforward_min_correlation,
            time_constant=p.feedforward_adaptation_time_constant, min_speed=p.adaptation_min_speed), self.dt)

    @property
    def steering_angle(self) -> float:
        return self._steer

    def voltage_demand(self, throttle: float, motor_speed_left: float, motor_speed_right: float) -> float:
        """V_cmd [V] for a pedal position: back-EMF of the mean rear motor speed plus throttle * R * I_max."""
        omega = 0.5 * (motor_speed_left + motor_speed_right)
        v = self.back_emf_constant * omega + throttle * self.motor_resistance * self.params.max_current
        return clamp(v, 0.0, self.supply_voltage)

    def step(self, *, t: float, x: float, y: float, yaw: float, vx: float, vy: float, yaw_rate: float,
             motor_speed_left: float, motor_speed_right: float) -> DriverInput:
        """One control period of the driver: path-following steering, speed-profile throttle, pedal map.

        Parameters
        ----------
        t : float
            Sim time [s].
        x, y : float
            CG position in the world frame [m].
        yaw : float
            Heading [rad], counter-clockwise from +x (REP 103).
        vx, vy : float
            CG velocity in the body frame [m/s].
        yaw_rate : float
            [rad/s] about +z.
        motor_speed_left, motor_speed_right : float
            MEASURED rear motor shaft speeds [rad/s] (what the pedal-to-voltage map uses).

        Returns
        -------
        DriverInput
            ``steering_angle`` [rad], ``throttle`` [-] in [0, 1] and ``voltage_demand`` V_cmd [V] of this step
            (the paper's driver voltage command, before the differential action of eqs 42-44); the last one
            again, with :attr:`valid` False, for a non-finite input.
        """
        total = t + x + y + yaw + vx + vy + yaw_rate + motor_speed_left + motor_speed_right
        if total - total != 0.0:  # some input is NaN or infinite (a sum of finite floats is finite)
            self.valid = False
            return self._last
        self.valid = True
        s, lateral, path_heading, _ = self.path.project(x, y, self.progress)
        self.progress, self.lateral_error = s, lateral
        self.heading_error = math.remainder(yaw - path_heading, math.tau)
        speed = math.hypot(vx, vy)

        override = self.steering_override
        if override is not None and (self.override_start_time is not None or s >= override.start_distance):
            if self.override_start_time is None:
                self.override_start_time = t
            steer = override.angle(t - self.override_start_time)
        else:
            steer = self._preview_steering(x, y, yaw, vx, vy, yaw_rate, speed, s, lateral, path_heading)
            self._adapt(steer, speed, yaw_rate)
            if self.lead_estimator is not None:
                self.feedforward_time = self.lead_estimator.update(steer, yaw_rate, vx, vy,
                                                                   retime=self._may_retime(s, speed))
        self._steer = steer

        throttle = self._throttle(s, vx)
        voltage = self.voltage_demand(throttle, motor_speed_left, motor_speed_right)
        self._last = DriverInput(steering_angle=steer, throttle=throttle, voltage_demand=voltage)
        return self._last

    # --- lateral -----------------------------------------------------------------------------------
    def _preview_steering(self, x: float, y: float, yaw: float, vx: float, vy: float, yaw_rate: float,
                          speed: float, s: float, lateral: float, path_heading: float) -> float:
        p = self.params
        path = self.path
        preview = clamp(p.preview_time * speed, p.preview_distance_min, p.preview_distance_max)
        px, py, _ = path.pose(s + preview)
        dx, dy = px - x, py - y
        # preview point in the frame of the CG's velocity: the pure-pursuit arc's curvature
        # aim with the velocity direction (course = yaw + beta) so that a steadily cornering car with body slip
        # has no offset, but trust at most max_course_slip of beta: in a slide (spinning rear wheels, split-mu
        # launch) the driver steers by where the car points, i.e. counter-steers the yaw
        if vx > p.low_speed:
            beta = math.atan2(vy, vx)
            course = yaw + clamp(beta, -p.max_course_slip, p.max_course_slip)
        else:
            course = yaw
        c, sn = math.cos(course), math.sin(course)
        lx, ly = dx * c + dy * sn, dy * c - dx * sn
        pursuit = 2.0 * ly / (lx * lx + ly * ly)
        # the same arc for a car exactly on the path (at s, along its tangent): what pursuit asks for the path's
        # own bending, so that the difference is the error feedback alone
        c0, s0 = math.cos(path_heading), math.sin(path_heading)
        ex, ey = dx - lateral * s0, dy + lateral * c0  # from the foot point (x, y) - lateral * normal
        lx0, ly0 = ex * c0 + ey * s0, ey * c0 - ex * s0
        on_path = 2.0 * ly0 / (lx0 * lx0 + ly0 * ly0)
        kappa = path.curvature(s + self.feedforward_time * speed) + pursuit - on_path
        limit = p.max_steering_angle
        demand = (self.wheelbase + self.understeer_gradient * speed * speed) * kappa
        if vx > p.low_speed:
            # no more lock than the front tyres can use: front slip angle delta - atan((vy + l_f r) / vx) within
            # +-alpha_max, as a driver feels the steering go light past the aligning-torque peak
            front = math.atan2(vy + self.cg_to_front_axle * yaw_rate, vx)
            demand = clamp(demand, front - p.max_front_slip_angle, front + p.max_front_slip_angle)
        demand = clamp(demand, -limit, limit)
        step = self._lag * (demand - self._steer)
        max_step = p.max_steering_rate * self.dt
        step = clamp(step, -max_step, max_step)
        return clamp(self._steer + step, -limit, limit)

    def _may_retime(self, s: float, speed: float) -> bool:
        """Whether the path's curvature is constant (within driver.feedforward_retime_curvature) over every point
        the adapted lead can read, s + v [T_min, T_max]: there a new lead leaves the feed-forward unchanged."""
        p = self.params
        near, far = s + p.feedforward_time_min * speed, s + p.feedforward_time_max * speed
        curvature = self.path.curvature
        samples = [curvature(near + (far - near) * i / 8.0) for i in range(9)]
        return max(samples) - min(samples) <= p.feedforward_retime_curvature

    def _adapt(self, steer: float, speed: float, yaw_rate: float) -> None:
        p = self.params
        if speed < p.adaptation_min_speed:
            return
        kappa = yaw_rate / speed
        if abs(kappa) < p.adaptation_min_curvature or abs(speed * yaw_rate) > p.adaptation_max_lateral_acceleration:
            return
        if abs(steer - self._steer) > p.adaptation_max_steering_rate * self.dt or steer * kappa <= 0.0:
            return
        measured = (steer / kappa - self.wheelbase) / (speed * speed)
        measured = clamp(measured, p.understeer_gradient_min, p.understeer_gradient_max)
        gain = self.dt / p.adaptation_time_constant
        gain = gain if gain < 1.0 else 1.0  # min(1, .)
        self.understeer_gradient += (measured - self.understeer_gradient) * gain

    # --- longitudinal ------------------------------------------------------------------------------
    def _released_throttle(self) -> float:
        """The pedal after lift-off: u_0 max(0, 1 - n dt / T_r) at the n-th step from it (0 at once for T_r 0)."""
        release = self.params.pedal_release_time
        if release <= 0.0:
            return 0.0
        self._release_steps += 1
        return self._release_from * max(0.0, 1.0 - self._release_steps * self.dt / release)

    def _throttle(self, s: float, vx: float) -> float:
        policy = self.throttle_policy
        if not self.lifted and s >= policy.lift_off_distance:
            self.lifted = True
            self._release_from, self._release_steps = self._last.throttle, 0  # u_0: the pedal of the step before
        if self.lifted:
            return self._released_throttle()
        if policy.mode == "full":
            return 1.0
        p = self.params
        error = self.speed_profile(s) - vx
        u = p.speed_kp * error + p.speed_ki * self._integral
        # conditional integration: integrate unless it would push further into saturation
        if (0.0 < u < 1.0) or (u >= 1.0 and error < 0.0) or (u <= 0.0 and error > 0.0):
            self._integral += error * self.dt
            u = p.speed_kp * error + p.speed_ki * self._integral
        return clamp(u, 0.0, 1.0)

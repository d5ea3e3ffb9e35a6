"""The voltage integrator: the driver's V_cmd through the differential action, then the controllers, by mode.

Per 5 ms step, from /driver/input, /control/yaw, /control/slip and /estimation/traction:

1. Differential action (eqs 42-44, :mod:`edtsc_control.differential`): V_l, V_r = V_cmd (1 -+ t tan(delta) / (2L)).
2. By ``mode``:

   ``off``          the differential action only: the paper's "without FIS" baseline.
   ``independent``  plus the yaw PI's N_z as a left/right split and the slip PIDs' corrections, summed naively
                    (the conflict the paper describes, kept as a second baseline). N_z = (t/2)(F_RR - F_RL) with
                    F = K_t I / (G r), so the current difference is dI = I_R - I_L = 2 N_z G r / (t K_t), turned
                    into volts by the steady-state volts per ampere Z(v) below and split as V_l -= dV/2,
                    V_r += dV/2.
   ``fis``          plus the FIS corrections (Table II): V_i += I_fs Z(v) (k (V_corr,i - m) + k_tr m), with
                    m = (V_corr,l + V_corr,r) / 2 the common part (traction) and k = ``fis.gain``,
                    k_tr = ``fis.traction_gain`` (equal gains give the paper's V_i += k V_corr,i I_fs Z(v)).

   Steady-state volts per ampere of a motor driving a gripping tyre, Z(v) [ohm]. The motor is a near speed
   source, I = (V - K_b omega_m) / R, and the differential action already matches the back-EMFs to the
   wheels' kinematic speeds. An extra current dI makes dF = K_t dI / (G r) of tyre force, which the tyre only
   carries with more slip, dlambda = dF / C_x; the wheel then turns faster by dlambda v / r, and the back-EMF
   rises by K_b v dlambda / (G r). So dV = dI (R + K_b K_t |v| / (C_x G^2 r^2)) = Z(v) dI.
   Engineering correction to the brief's dV = R dI (which holds only for a wheel held at fixed speed): with
   C_x = ``integrator.longitudinal_slip_stiffness`` the slip term is 15x R at 100 km/h (Z = 0.116 ohm vs
   7 mOhm), so R dI would ask for a fifteenth of the intended yaw moment there; at standstill Z = R.

   FIS actuation, and why additive in units of I_fs Z(v): V_cmd is almost all back-EMF (~200 V at 100 km/h),
   so a multiplicative factor (1 + k V_corr) on the whole voltage would act in proportion to speed (1 % = 2 V
   = 290 A at the wheel-held-still rate) and be untunable; an additive share of the 300 V supply limit is
   as coarse (1 % = 3 V). Instead one unit of V_corr asks for I_fs of current at steady state, at any speed:
   with I_fs the driver's full-throttle current I_max (250 A), V_corr = +-1 at k = 1 is one full-throttle
   torque share. The gain k (``fis.gain``) scales it; the paper warns that a high gain oscillates
   (config/control.yaml gives the closed-loop evidence behind the default).

   Extensions of the paper's FIS in mode ``fis`` (issue 12; each 0 gives the paper's FIS exactly, the preset
   config/presets/paper.yaml). The FIS stays the one integrator of traction and yaw control; what feeds it:

   - PI-shaped yaw input (``fis.yaw_integral_gain`` k_I [1/s]): the FIS's yaw-rate error input is
     e_FIS = e_f + k_I S - T_ff r (e_f = gamma_err unless filtered, below), with S = int(gamma_err) dt
     (backward Euler). The Mamdani FIS is a static map, so the paper's loop is proportional only and leaves
     the steady part of the error of a long corner (the tyres' own turn-in moment against the differential);
     k_I removes it. Anti-windup: |k_I S| <= the yaw-rate error range, and S does not integrate further while
     e_FIS is clipped in the error's direction.
     A share w of it (``fis.yaw_integral_reference_share``, 0 = S alone, the default) can be a ratio to the
     reference instead: k_I ((1 - w) S + w rho gamma_des), rho' = gamma_err gamma_des / (gamma_des^2 + eps^2)
     [1/s] (eps = ``fis.yaw_integral_reference_floor`` [rad/s]; backward Euler, leaky and clipped as S,
     |rho gamma_des| <= range / k_I). In a steady corner rho gamma_des grows as S does, times gamma_des^2 /
     (gamma_des^2 + eps^2); what it learns is the error's ratio to the reference (the car's steady-state gain
     against the reference model's), so it changes sign with gamma_des. Why: S, wound up in one corner, pushes the
     next, opposite one the wrong way (on ``track``'s S-bend at 14.3 s it held the FIS's input at +0.4 of its range
     while the error was +0.005 rad/s, and the car overshot into the right turn: the run's peak error;
     docs/CONTROL_DESIGN.md section 14). On a straight (|gamma_des| << eps) rho learns nothing.
   - Reference feedforward (``fis.reference_feedforward_time`` T_ff [s]): r = d(gamma_des)/dt through a
     first-order filter of time constant ``fis.reference_rate_filter_time_constant`` (backward Euler of
     s / (tau s + 1); gamma_des carries the wheel-speed noise). The reference's own dynamics need the yaw
     moment I_z r; the FIS makes about K_FIS of moment per rad/s of e_FIS, so T_ff = I_z / K_FIS asks for it
     before an error builds up (a negative e_FIS asks for counter-clockwise moment). Its own speed schedule
     (``fis.reference_feedforward_speed_exponent`` q): T_ff (v_s / max(|v|, v_min))^q, because the lag that
     the feedforward makes up is a low-speed one: measured in process (seed 1, the other gains the defaults of
     2026-12-16 night), T_ff 0 / 0.017 / 0.035 / 0.05 s gave yaw-rate error RMS reductions of 64 / 71 / 76 / 76 %
     on ``track`` and 68 / 81 / 84 / 76 % on ``dlc40`` (~11-15 m/s), but 72 / 68 / 59 / 50 % on ``dlc100``
     (28 m/s): one constant T_ff cannot serve both.
     S and r are reset below ``yaw_controller.min_speed`` (as the yaw PI's integral) and on a mode change.

   - Gyro-noise filter (``fis.yaw_error_filter_time_constant`` tau_e [s], 0 = none): the proportional part of
     e_FIS is gamma_err through a first-order low-pass, e_f,k = (tau_e e_f,k-1 + dt gamma_err,k) / (tau_e + dt)
     (backward Euler). At the loop gains the issue asks for, the gyro's white noise (3 mrad/s per sample) drives
     the motors and comes back as real yaw jitter at 20-50 Hz (in closed loop on dlc100 with range 0.1 rad/s it
     vanished with the gyro noise set to 0); the integral uses the raw error (it filters it itself).
   - Speed schedule (``fis.schedule_speed_exponent`` p, ``fis.schedule_reference_speed`` v_s): e_FIS is
     multiplied by (v_s / max(|v|, v_min))^p before the FIS normalises it (v_min = ``yaw_controller.min_speed``),
     i.e. the yaw-rate error range becomes range (max(|v|, v_min) / v_s)^p. The car's own yaw damping falls as
     1/v while the loop's delays (sampling, one-step pipeline, motor L/R) do not, so the gain the loop
     tolerates falls with speed; p > 0 lowers the FIS's gain at speed and raises it at low speed.

   and what it drives:

   - slip PID under the FIS (``fis.slip_pid_weight`` w_s): V_i += w_s u_i, u_i <= 0 the slip PID's
     correction of motor i. The FIS's slip part acts in units of I_fs Z(v), ~1.75 V near standstill, while a
     wheel spinning away at launch needs a cut of the order of its excess back-EMF (tens of volts: the
     driver's demand follows the spinning wheel), which the PID gives; the FIS's common (traction) part
     still shapes the drive below the PID's limit, so the two cooperate instead of conflicting.

3. Corrections never reverse a motor: a corrected command is floored at 0 V (at min(V_diff, 0) for a negative
   demand). This floor is about the direction of rotation, not torque: 0 V is zero torque only at standstill
   (at speed it brakes, with the inverter's full current limit: zero torque is the back-EMF K_b omega_m,
   :mod:`edtsc_control.neutral`). At speed it never binds (V ~ back-EMF, ~200 V at 100 km/h, far above any
   correction); near standstill the back-EMF is ~0 and a cut of a couple of volts, e.g. the slip PID reacting
   to a noisy slip estimate at launch, would otherwise drive the car backwards (seen in closed loop on the
   ``track`` start). The driver's own demand is >= 0 (driver model), so 0 V is also the lowest voltage it asks.
4. Saturation to +-``motor.supply_voltage``.
5. The command gate (:mod:`edtsc_control.command_gate`, config ``gate.*``), last, in every mode and after the
   fallback chain below: the correction bound Z(v) I_corr(v) around V_diff, the per-step slew limit, and the
   inverter's current window K_b omega_m +- R I_max at the measured shaft speeds of /motors/feedback (the
   no-slip v / (r G) when none has been received). Its schedule's speed is the traction estimate's, or the
   no-slip speed of the measured shaft speeds when that is not usable. Which limit bound is
   ``FisOutput.gate_limits`` (GateFlags.bits); the gate also replaces any non-finite command by zero torque, so
   no non-finite value reaches a motor.
6. With ``command.interface: current`` (a torque-controlled inverter, config/car.yaml), the gated command is
   also turned into per-motor current set-points (/motors/current_command, MotorCurrent) through the motor model
   (eqs 1-2, :mod:`edtsc_control.current_command`): the same control law, the same yaw moment at steady state;
   the SIL plant then tracks those instead of the volts (edtsc_plant/current_loop.py).

Faults (issue 15): every input goes through an :class:`~edtsc_common.watchdog.InputWatchdog` on the node's clock
(``now_ns``; by default the step count times dt, which is the stamp in lockstep), and the command through the
fallback chain (:mod:`edtsc_control.fallback`): a stale or non-finite yaw, slip or traction input gives the
differential action alone (level 1), a stale or non-finite driver input or rear wheel speeds ramp the torque to
zero (level 2, V -> K_b omega_m), and recovery is rate-limited back to the controller's command. An input passed
as None was not received this step: its last value is held until the watchdog calls it stale. Non-finite values
never reach the plant; steps with a non-finite input are counted in :attr:`rejected_inputs`.
The FisOutput carries the normalised FIS inputs in every mode (zero below ``fis.min_speed``; in mode ``fis`` the
yaw input is the shaped e_FIS, elsewhere gamma_err) and the correction factors actually applied (0 outside ``fis``
mode, and 0 while the fallback chain is not at level NORMAL), the gate's ``gate_limits`` bits and the fallback
chain's level of the step (``fallback_level``, FallbackLevel), so that every command's level is on the wire.
"""

from __future__ import annotations

import math
from math import isfinite as _isfinite
from operator import attrgetter

from edtsc_common.run import MODES
from edtsc_common.scalar import clamp
from edtsc_common.signals import (
    DriverInput,
    FisOutput,
    MotorCurrent,
    MotorFeedback,
    MotorVoltage,
    SlipControl,
    TractionEstimate,
    WheelSpeeds,
    YawControl,
)
from edtsc_common.watchdog import InputWatchdog
from edtsc_control.command_gate import CommandGate, GateLimits
from edtsc_control.current_command import current_setpoints
from edtsc_control.differential import differential_voltages
from edtsc_control.fallback import FallbackChain, FallbackLevel, FallbackParams
from edtsc_control.fis import MamdaniFis
from edtsc_control.neutral import zero_torque_command
from edtsc_control.params import ControlParams

__all__ = ["INPUT_CHECKS", "LEVEL1_INPUTS", "LEVEL2_INPUTS", "VoltageIntegrator"]

# the fields of each input that must be finite for it to be usable
INPUT_CHECKS = {
    "driver": ("voltage_demand", "steering_angle"),
    "yaw": ("yaw_rate_reference", "yaw_rate_error", "yaw_moment"),
    "slip": ("voltage_correction_left", "voltage_correction_right"),
    "traction": ("slip_ratio_left", "slip_ratio_right", "vehicle_speed"),
    "wheels": ("rear_left", "rear_right"),
}
LEVEL1_INPUTS = ("yaw", "slip", "traction")  # unusable: the differential action alone (fallback.py)
LEVEL2_INPUTS = ("driver", "wheels")  # unusable: ramp to zero torque


# per input, its INPUT_CHECKS fields as one C-level getter (every entry names at least two fields: a tuple)
_CHECKED_FIELDS = {name: attrgetter(*fields) for name, fields in INPUT_CHECKS.items()}


def _usable(name: str, value) -> bool:
    """Received, finite where it matters, and not flagged invalid (an estimator holding its last good estimate on
    a non-finite measurement says so: that estimate is stale, whatever its values)."""
    # map/attrgetter instead of a generator expression: ~11 calls a step on the 5 ms path (docs/measurements.md)
    return (value is not None and getattr(value, "valid", True)
            and all(map(_isfinite, _CHECKED_FIELDS[name](value))))


class VoltageIntegrator:
    """Builds /motors/voltage_command (and /control/fis) from the driver and the controllers."""

    def __init__(self, params: ControlParams, *, mode: str, dt: float = 0.005,
                 fallback: FallbackParams | None = None, watch_wheels: bool = False, run_token: int = 0,
                 interface: str = "voltage") -> None:
        """``fallback``: the chain's parameters (None: config/'s defaults); ``watch_wheels``: the rear wheels
        are an input; ``run_token``: stamped on every command (``MotorVoltage.run_token``,
        edtsc_common.command_token; 0: none); ``interface`` current: :meth:`step` adds the current set-points
        (module docstring, 6)."""
        if not (dt > 0.0 and interface in ("voltage", "current")):
            raise ValueError(f"dt must be > 0 and interface voltage or current, got {dt!r}, {interface!r}")
        self.run_token = int(run_token)
        self.fallback_params = fallback if fallback is not None else FallbackParams.from_values(
            _default_values(), prefix="fallback")
        self.fallback = FallbackChain(self.fallback_params, dt=dt)
        # configured_dt [s]: the period of ``gate.max_voltage_step`` and of the default clock
        self.interface, self.configured_dt = interface, dt
        self._watched = (*LEVEL2_INPUTS, *LEVEL1_INPUTS) if watch_wheels else ("driver", *LEVEL1_INPUTS)
        self._watched_level2 = tuple(name for name in LEVEL2_INPUTS if name in self._watched)  # in that order
        self._dt_ns = round(dt * 1e9)
        self._steps = 0
        self.watchdog: InputWatchdog | None = None  # started at the first step's clock
        self._held: dict[str, object] = {}  # the last value received per input
        self._neutral_speed = math.nan  # [m/s] the last usable vehicle speed (zero-torque command without wheels)
        self.gate = CommandGate(GateLimits.from_params(params))
        self._no_slip_motor_speed = 1.0 / (params.vehicle.wheel_radius * params.motor.gear_ratio)  # [rad/m]
        self._gate_reference: tuple[float, float] | None = None  # V_diff of this step [V]; None: no usable driver
        self._feedback: MotorFeedback | None = None  # the last motor feedback received
        self.params = params
        self.dt = dt  # [s] step of the FIS input shaping's integral and reference rate
        self.mode = mode
        vehicle, motor = params.vehicle, params.motor
        self._wheelbase = vehicle.wheelbase
        self._track = vehicle.track_width
        self._max_steering = params.integrator.max_steering_angle
        self._supply = motor.supply_voltage
        self._resistance = motor.resistance
        self._back_emf, self._max_current = motor.back_emf_mechanical, motor.max_current
        self.last_current = MotorCurrent(left=0.0, right=0.0, run_token=self.run_token)
        # Z(v) = R + slip_term |v|, slip_term = K_b K_t / (C_x G^2 r^2) [ohm s/m]
        self._slip_term = (motor.back_emf_mechanical * motor.torque_constant
                           / (params.integrator.longitudinal_slip_stiffness * motor.gear_ratio**2
                              * vehicle.wheel_radius**2))
        # dI [A] per N m of N_z: dI = 2 N_z G r / (t K_t)
        self._amps_per_yaw_moment = 2.0 * motor.gear_ratio * vehicle.wheel_radius / (vehicle.track_width
                                                                                      * motor.torque_constant)
        self._set_fis_shaping(params)
        self.reset()
        self.fis = MamdaniFis(params.fis)
        self.rejected_inputs = 0  # steps with a non-finite input (held command or differential-only fallback)
        self.last_command = MotorVoltage(left=0.0, right=0.0)
        self.last_fis = FisOutput(0.0, 0.0, 0.0, 0.0, 0.0)

    def _set_fis_shaping(self, params: ControlParams) -> None:
        """The FIS's input shaping and output scaling from ``fis.*`` (module docstring, steps 2-3)."""
        self._amps_per_correction = params.fis.gain * params.fis.full_scale_current  # k I_fs [A]
        self._amps_per_common_correction = params.fis.traction_gain * params.fis.full_scale_current  # k_tr I_fs
        self._fis_min_speed = params.fis.min_speed
        fis = params.fis
        self._yaw_integral_gain = fis.yaw_integral_gain
        self._feedforward_time = fis.reference_feedforward_time
        self._feedforward_exponent = fis.reference_feedforward_speed_exponent
        self._integral_leak_time = fis.yaw_integral_leak_time
        self._rate_filter = fis.reference_rate_filter_time_constant
        self._slip_pid_weight = fis.slip_pid_weight
        self._error_filter = fis.yaw_error_filter_time_constant
        self._error_range = fis.yaw_rate_error_range
        self._shaping_min_speed = params.yaw_controller.min_speed
        self._schedule_speed = fis.schedule_reference_speed
        self._schedule_exponent = fis.schedule_speed_exponent
        self._integral_limit = (fis.yaw_rate_error_range / fis.yaw_integral_gain if fis.yaw_integral_gain > 0.0
                                else 0.0)
        self._reference_share = fis.yaw_integral_reference_share
        self._reference_floor = fis.yaw_integral_reference_floor

    @property
    def mode(self) -> str:
        return self._mode

    @mode.setter
    def mode(self, value: str) -> None:
        """Switch mode (allowed between any two steps; the FIS input shaping's state is reset)."""
        if value not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {value!r}")
        self._mode = value
        self.reset()

    def reset(self) -> None:
        """Zero the state of the FIS input shaping: e_f, the integrals S [rad] and rho [-], the reference rate r
        [rad/s^2]."""
        self.yaw_error_sum = 0.0  # S [rad]
        self.yaw_integral_ratio = 0.0  # rho [-]
        self.reference_rate = 0.0  # r [rad/s^2], filtered d(gamma_des)/dt
        self.filtered_error: float | None = None  # e_f [rad/s]; None until the first step (starts at gamma_err)
        self._previous_reference: float | None = None  # gamma_des of the last step [rad/s]

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next :meth:`step`: a measured period (``sync.policy latest``, bounded) instead of
        the configured one. The FIS input shaping's integral S, the reference-rate and error filters, the fallback
        chain's recovery slew and the gate's slew limit act over it; their state is kept. (The default clock,
        step count times the configured dt, is only used without ``now_ns``: in lockstep.)"""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite time step, got {dt!r}")
        if dt != self.dt:
            self.dt = dt
            self.fallback.set_dt(dt)
            self.gate.set_step_scale(dt / self.configured_dt)

    def after_retune(self) -> None:
        """After a parameter change applied in place (edtsc_common.retune): the input watchdog, built at the first
        step, takes the new ``fallback.input_timeout``; its samples are kept."""
        if self.watchdog is not None:
            self.watchdog.set_timeouts(dict.fromkeys(self._watched, self.fallback_params.input_timeout_ns))

    def schedule(self, speed: float) -> float:
        """The speed schedule's factor (v_s / max(|v|, v_min))^p [-] on the FIS's yaw input."""
        if self._schedule_exponent == 0.0:
            return 1.0
        floor = self._shaping_min_speed
        return (self._schedule_speed / max(abs(speed), floor)) ** self._schedule_exponent

    def feedforward_time(self, speed: float) -> float:
        """T_ff(v) = T_ff (v_s / max(|v|, v_min))^q [s], the reference feedforward's time at speed v [m/s]."""
        if self._feedforward_exponent == 0.0:
            return self._feedforward_time
        floor = self._shaping_min_speed
        return self._feedforward_time * (self._schedule_speed / max(abs(speed), floor)) ** self._feedforward_exponent

    def shaped_yaw_rate_error(self, yaw: YawControl, speed: float) -> float:
        """e_FIS [rad/s] = s(v) (e_f + k_I S - T_ff(v) r), advancing e_f, S (or rho) and r by one step (mode
        ``fis``)."""
        scale = self.schedule(speed)
        feedforward_time = self.feedforward_time(speed)
        if abs(speed) < self._shaping_min_speed:
            self.reset()
            return scale * yaw.yaw_rate_error
        previous = self._previous_reference
        delta = 0.0 if previous is None else yaw.yaw_rate_reference - previous  # no kick on the first step
        self._previous_reference = yaw.yaw_rate_reference
        self.reference_rate = (self._rate_filter * self.reference_rate + delta) / (self._rate_filter + self.dt)
        error = yaw.yaw_rate_error
        filtered = error if self.filtered_error is None else ((self._error_filter * self.filtered_error
                                                                + self.dt * error) / (self._error_filter + self.dt))
        self.filtered_error = filtered
        if self._yaw_integral_gain == 0.0:
            return scale * (filtered - feedforward_time * self.reference_rate)
        reference = yaw.yaw_rate_reference
        unclipped = scale * (filtered + self._yaw_integral_gain * self.yaw_error_integral
                             - feedforward_time * self.reference_rate)
        saturated = abs(unclipped) >= self._error_range and unclipped * error > 0.0
        if not saturated:  # conditional integration: no wind-up while the FIS input is clipped
            # a leaky integral forgets a corner's wind-up (module docstring)
            leak = math.exp(-self.dt / self._integral_leak_time) if self._integral_leak_time > 0.0 else 1.0
            limit = self._integral_limit
            if self._reference_share < 1.0:
                self.yaw_error_sum = clamp(self.yaw_error_sum * leak + error * self.dt, -limit, limit)
            if self._reference_share > 0.0:
                floor = self._reference_floor
                ratio = self.yaw_integral_ratio * leak + self.dt * error * reference / (reference**2 + floor**2)
                bound = limit / max(abs(reference), floor)
                self.yaw_integral_ratio = clamp(ratio, -bound, bound)
        return scale * (filtered + self._yaw_integral_gain * self.yaw_error_integral
                        - feedforward_time * self.reference_rate)

    @property
    def yaw_error_integral(self) -> float:
        """The integral term over k_I [rad] at this step's reference: (1 - w) S + w rho gamma_des (w =
        ``fis.yaw_integral_reference_share``; w 0 is S itself, bit for bit), so the ratio's share follows the
        reference (module docstring)."""
        share = self._reference_share
        if share == 0.0:
            return self.yaw_error_sum
        reference = 0.0 if self._previous_reference is None else self._previous_reference
        if share == 1.0:
            return self.yaw_integral_ratio * reference
        return (1.0 - share) * self.yaw_error_sum + share * self.yaw_integral_ratio * reference

    def volts_per_ampere(self, speed: float) -> float:
        """Z(v) [ohm]: steady-state motor voltage per ampere of drive current at vehicle speed v [m/s]."""
        return self._resistance + self._slip_term * abs(speed)

    def yaw_moment_split(self, yaw_moment: float, speed: float) -> float:
        """dV = V_r - V_l [V] that makes the yaw moment N_z [N m] at steady state at speed v (independent)."""
        return self.volts_per_ampere(speed) * self._amps_per_yaw_moment * yaw_moment

    def step(self, driver: DriverInput | None, yaw: YawControl | None, slip: SlipControl | None,
             traction: TractionEstimate | None, feedback: MotorFeedback | None = None,
             wheels: WheelSpeeds | None = None, *, now_ns: int | None = None) -> tuple[MotorVoltage, FisOutput]:
        """One control step: :meth:`control_step`, then the command gate (step 5 of the module docstring).

        ``feedback`` (/motors/feedback): the measured shaft speeds omega_m [rad/s] of the gate's current window
        (the last one received is held; before the first, the no-slip v / (r G) of the traction estimate's speed).
        The other arguments as :meth:`control_step`. Returns the gated rear motors' voltages [V] and the FisOutput
        with ``gate_limits`` set.
        """
        command, fis = self.control_step(driver, yaw, slip, traction, wheels, now_ns=now_ns)
        if feedback is not None:
            self._feedback = feedback
        held = self._held.get("traction")
        speed = held.vehicle_speed if held is not None else math.nan
        if self._feedback is None:
            omega = speed * self._no_slip_motor_speed
            motor_speed = (omega, omega)
        else:
            motor_speed = (self._feedback.speed_left, self._feedback.speed_right)
            if not math.isfinite(speed):  # the schedule's speed from the shafts when the estimate has none
                speed = 0.5 * (motor_speed[0] + motor_speed[1]) / self._no_slip_motor_speed
        z = self.volts_per_ampere(speed) if math.isfinite(speed) else math.nan
        # the correction bound is about corrections to the driver's command: without a usable driver input (the
        # fallback's ramp to zero torque) there is none to bound, and the command is its own reference; the slew
        # limit and the inverter's current window still apply
        reference = self._gate_reference if self._gate_reference is not None else (command.left, command.right)
        (left, right), flags = self.gate.step((command.left, command.right), reference, motor_speed,
                                              speed=speed, volts_per_ampere=z)
        fis.gate_limits = flags.bits  # a new FisOutput each step (control_step)
        self.last_command = MotorVoltage(left=left, right=right, run_token=self.run_token)
        self.last_fis = fis
        if self.interface == "current":
            self.last_current = self._current_command(reference, motor_speed, z)
            return self.last_command, self.last_fis, self.last_current
        return self.last_command, self.last_fis

    def _current_command(self, reference: tuple[float, float], motor_speed: tuple[float, float],
                         z: float) -> MotorCurrent:
        """Step 6 (``interface`` current): the gated command as current set-points I* [A] through the motor model
        (eqs 1-2, :func:`~edtsc_control.current_command.current_setpoints`): the common part of V_diff (the
        gate's reference) at the mean shaft speed over R, each correction V - V_diff over Z(v);
        |I*| <= motor.max_current. A non-finite input (no shaft speed, no speed for Z) sends 0 A, zero torque,
        flagged."""
        command = self.last_command
        limit = self._max_current
        volts = (command.left, command.right)
        base = tuple(b if math.isfinite(b) else v for b, v in zip(reference, volts, strict=True))
        setpoints = current_setpoints(volts, base, motor_speed, back_emf_constant=self._back_emf,
                                      resistance=self._resistance, volts_per_ampere=z, max_current=limit)
        out, bits = [0.0, 0.0], 0
        for i, amps in enumerate(setpoints):
            if not math.isfinite(amps):
                bits |= 4
                continue
            if abs(amps) >= limit:
                bits |= 1 << i
            out[i] = amps
        return MotorCurrent(left=out[0], right=out[1], limits=bits, run_token=self.run_token)

    def control_step(self, driver: DriverInput | None, yaw: YawControl | None, slip: SlipControl | None,
                     traction: TractionEstimate | None, wheels: WheelSpeeds | None = None, *,
                     now_ns: int | None = None) -> tuple[MotorVoltage, FisOutput]:
        """The controller's command (steps 1-4 of the module docstring) through the fallback chain, before the
        gate.

        Parameters
        ----------
        driver : DriverInput or None
            ``voltage_demand`` V_cmd [V] and ``steering_angle`` delta [rad] for the differential action
            (eqs 42-44).
        yaw : YawControl or None
            ``yaw_rate_error`` gamma_err [rad/s] (eq. 45, FIS input) and ``yaw_moment`` N_z [N m]
            (``independent`` mode).
        slip : SlipControl or None
            ``voltage_correction_left/right`` [V] (<= 0) of the slip PIDs.
        traction : TractionEstimate or None
            ``slip_ratio_left/right`` lambda [-] (FIS inputs) and ``vehicle_speed`` v [m/s] for Z(v).
        wheels : WheelSpeeds or None
            The rear wheel speeds [rad/s] for the zero-torque command K_b omega_wheel / G (watched with
            ``watch_wheels``).
        now_ns : int or None
            The node's clock [ns]; None: the step count times dt.

        Each None input was not received this step (its last value is held; module docstring).

        Returns
        -------
        tuple of (MotorVoltage, FisOutput)
            The rear motors' voltages [V], saturated to +-``motor.supply_voltage``, and the FIS's normalised
            inputs and outputs [-] (Table II; zeros while the controller's command is not used).
        """
        now = self._steps * self._dt_ns if now_ns is None else now_ns
        self._steps += 1
        usable = self._receive(now, driver=driver, yaw=yaw, slip=slip, traction=traction, wheels=wheels)
        held = self._held
        # list comprehensions, not generator expressions, on the 5 ms path: the same tuples, a third of the cost
        level2 = tuple([name for name in self._watched_level2 if not usable[name]])
        level1 = tuple([name for name in LEVEL1_INPUTS if not usable[name]])
        if usable["traction"]:
            self._neutral_speed = held["traction"].vehicle_speed
        # the last rear wheel speeds received, stale or not: one consistent source for V_0 across a gap (a switch
        # to the vehicle speed mid-ramp would step V_0 by the rear slip, tens of volts at wheelspin)
        wheels_held = held.get("wheels")
        neutral = self._neutral(wheels_held if wheels_held is not None and _usable("wheels", wheels_held) else None)
        differential = controller = None
        self._gate_reference = None
        fis = None
        if usable["driver"]:
            driver = held["driver"]
            differential = self._differential(driver)
            self._gate_reference = differential
            if not level1:
                left, right, fis = self._controller_command(driver, held["yaw"], held["slip"], held["traction"])
                controller = (left, right)
        if controller is None:
            self.reset()  # the FIS input shaping restarts when the controller's command is used again
        left, right = self.fallback.step(now, level1=level1, level2=level2, controller=controller,
                                         differential=differential, neutral=neutral)
        return self._outputs(left, right, fis)

    def _outputs(self, left: float, right: float, fis: FisOutput | None) -> tuple[MotorVoltage, FisOutput]:
        """The step's two outputs: the command within +-``motor.supply_voltage`` [V], and its FisOutput (the
        controller's at level NORMAL, zeros otherwise) with the chain's level (``fallback_level``)."""
        level = self.fallback.level
        if fis is None or level != FallbackLevel.NORMAL:
            fis = FisOutput(0.0, 0.0, 0.0, 0.0, 0.0)
        fis.fallback_level = int(level)
        supply = self._supply
        self.last_command = MotorVoltage(left=clamp(left, -supply, supply), right=clamp(right, -supply, supply),
                                         run_token=self.run_token)
        self.last_fis = fis
        return self.last_command, self.last_fis

    def _receive(self, now: int, **inputs) -> dict[str, bool]:
        """Hold and watch this step's inputs; per input, whether its held value is fresh and finite."""
        if self.watchdog is None:
            timeout = self.fallback_params.input_timeout_ns
            self.watchdog = InputWatchdog(dict.fromkeys(self._watched, timeout), start_ns=now)
        watchdog, held, watched = self.watchdog, self._held, self._watched
        non_finite = False
        checked: dict[str, bool] = {}  # _usable of the values received this step (held now), computed once
        for name, value in inputs.items():
            if value is not None:
                held[name] = value
                if name in watched:
                    finite = checked[name] = _usable(name, value)
                    watchdog.sample(name, now, finite=finite)
                    non_finite = non_finite or not finite
        if non_finite:
            self.rejected_inputs += 1
        stale = watchdog.stale(now)
        return {name: name not in stale and (checked[name] if name in checked else _usable(name, held.get(name)))
                for name in inputs}

    def _neutral(self, wheels: WheelSpeeds | None) -> tuple[float, float]:
        """Zero torque V_0 [V]: K_b omega_m, omega_m = omega_wheel / G from the last finite rear wheel speeds,
        else from the last usable vehicle speed (:func:`~edtsc_control.neutral.zero_torque_command`)."""
        if wheels is not None:
            per_wheel = self.params.motor.back_emf_mechanical / self.params.motor.gear_ratio
            return per_wheel * wheels.rear_left, per_wheel * wheels.rear_right
        command = zero_torque_command(self.params, self._neutral_speed)
        return command.left, command.right

    def _differential(self, driver: DriverInput) -> tuple[float, float]:
        """The differential action alone (mode off, eqs 42-44) [V]."""
        return differential_voltages(driver.voltage_demand, driver.steering_angle, wheelbase=self._wheelbase,
                                     track_width=self._track, max_steering_angle=self._max_steering)

    def _controller_command(self, driver: DriverInput, yaw: YawControl, slip: SlipControl,
                            traction: TractionEstimate) -> tuple[float, float, FisOutput]:
        """Steps 1-3 of the module docstring in ``mode`` on finite inputs: (V_l, V_r) [V] before saturation, and
        the FisOutput."""
        base_left, base_right = self._differential(driver)
        left, right = base_left, base_right
        error_n = slip_left_n = slip_right_n = 0.0
        if abs(traction.vehicle_speed) >= self._fis_min_speed:
            # below fis.min_speed the FIS sees zero inputs (walking pace; slip ratio ill-conditioned)
            error = (self.shaped_yaw_rate_error(yaw, traction.vehicle_speed) if self._mode == "fis"
                     else yaw.yaw_rate_error)
            error_n, slip_left_n, slip_right_n = self.fis.normalise(error, traction.slip_ratio_left,
                                                                    traction.slip_ratio_right)
        elif self._mode == "fis":
            self.reset()
        correction_left = correction_right = 0.0
        if self._mode == "independent":
            split = self.yaw_moment_split(yaw.yaw_moment, traction.vehicle_speed)
            left += slip.voltage_correction_left - 0.5 * split
            right += slip.voltage_correction_right + 0.5 * split
        elif self._mode == "fis":
            correction_left, correction_right = self.fis.evaluate(error_n, slip_left_n, slip_right_n)
            # differential part (yaw moment) with fis.gain, common part (traction) with fis.traction_gain
            z = self.volts_per_ampere(traction.vehicle_speed)
            common = 0.5 * (correction_left + correction_right)
            left += z * (self._amps_per_correction * (correction_left - common)
                         + self._amps_per_common_correction * common)
            right += z * (self._amps_per_correction * (correction_right - common)
                          + self._amps_per_common_correction * common)
            if self._slip_pid_weight > 0.0:
                left += self._slip_pid_weight * slip.voltage_correction_left
                right += self._slip_pid_weight * slip.voltage_correction_right
        if self._mode != "off":
            # corrections never reverse a motor: at most down to 0 V (zero torque at standstill)
            floor_left = 0.0 if base_left > 0.0 else base_left  # min(base, 0), max(v, floor) as conditionals
            floor_right = 0.0 if base_right > 0.0 else base_right  # (edtsc_common.scalar: 10x cheaper)
            left = floor_left if floor_left > left else left
            right = floor_right if floor_right > right else right
        return left, right, FisOutput(
            correction_left=correction_left, correction_right=correction_right, input_yaw_rate_error=error_n,
            input_slip_ratio_left=slip_left_n, input_slip_ratio_right=slip_right_n,
        )


def _default_values():
    """config/'s defaults (the fallback keys of an integrator built without them)."""
    from edtsc_common.config import load_config

    return load_config()

"""Direct torque (traction) control: per rear wheel a PID on the slip-ratio error, acting on voltage (paper Fig. 4).

Per wheel i in (left, right) and step k (dt = 5 ms), e_k = lambda_ref - lambda_k with lambda the estimated slip
ratio of eq. 19 (from the torque observer, /estimation/traction):

    P_k = K_p e_k                                                  [V]
    I_k = clip(I_k-1 + K_i e_k dt, -U, 0)       (backward Euler)   [V]
    D_k = (tau D_k-1 - K_d (lambda_k - lambda_k-1)) / (tau + dt)   [V]
    u_k = clip(P_k + I_k + D_k, -U, 0)

D is the backward-Euler discretisation of K_d s / (tau s + 1) acting on -lambda (derivative on the measurement,
so a change of lambda_ref gives no kick), tau = ``derivative_filter_time_constant``. U =
``max_voltage_correction``. The correction only ever cuts drive (u <= 0, the SlipControl contract): the PID is a
slip LIMITER, with the driver's demand as the upper bound. Anti-windup: the integral is bounded to [-U, 0], so
while slip is below the reference it rests at 0 (no stored drive that would delay the next cut), and it never
stores more than U of cut, so once the slip is back below the reference by e the stored cut is gone within
U / (K_i e) seconds (P alone cancels it at once for e >= U / K_p); and in a step where integrating would push u
past -U, I advances only as far as the value that puts u exactly on -U (clamping), so under sustained
saturation it rests at -U - P - D and the cut eases as soon as the slip does.

Traction detection (the paper's scheme covers non-braking situations only): a wheel's PID is active while the
driver's throttle > ``throttle_threshold``, the wheel's slip ratio >= 0 and the estimated vehicle speed >=
``min_speed`` (below it the slip ratio is ill-conditioned and the PID limit-cycles a launch). Inactive, its
state is reset (I = 0, D = 0) and u = 0, so every traction phase starts bumpless from zero; the derivative
starts from the first active step's own slip (no kick from the jump between a braking and a traction slip
value). A non-finite slip, throttle or speed, or an estimate flagged invalid (held by the observer), freezes
that step: the last output is held, no state advances, and the step is counted in :attr:`held_steps`.
"""

from __future__ import annotations

import math

from edtsc_common.scalar import clamp
from edtsc_common.signals import DriverInput, SlipControl, TractionEstimate
from edtsc_control.params import ControlParams, SlipControllerParams


class WheelSlipPid:
    """The PID of one wheel (state: integral I [V], filtered derivative D [V], previous slip [-])."""

    def __init__(self, params: SlipControllerParams, *, dt: float) -> None:
        # Parameters are copied into attributes once (here, as in the yaw controller and the integrator): step()
        # runs every 5 ms and reads them as plain locals, not through the nested frozen dataclasses.
        self.reference = params.slip_ratio_reference
        self._kp = params.proportional_gain
        self._ki = params.integral_gain
        self._kd = params.derivative_gain
        self._tau = params.derivative_filter_time_constant
        self._limit = params.max_voltage_correction
        self._dt = dt
        self.reset()

    def set_dt(self, dt: float) -> None:
        """The next step's dt [s] (a measured period) of the integral and the derivative filter; state kept."""
        self._dt = dt

    def reset(self) -> None:
        self.integral = 0.0  # I [V]
        self.derivative = 0.0  # D [V]
        self.previous_slip: float | None = None  # lambda_k-1; None until the first active step (no kick)
        self.output = 0.0  # u [V]

    def step(self, slip: float) -> float:
        """One step of this wheel's PID (the module docstring's P_k, I_k, D_k, u_k; paper Fig. 4).

        Parameters
        ----------
        slip : float
            lambda_k [-], the wheel's estimated slip ratio (eq. 19) in an active (traction) step.

        Returns
        -------
        float
            u_k [V] in [-U, 0]: the voltage correction (a cut of drive only).
        """
        error = self.reference - slip
        previous = slip if self.previous_slip is None else self.previous_slip
        self.derivative = (self._tau * self.derivative - self._kd * (slip - previous)) / (self._tau + self._dt)
        self.previous_slip = slip
        proportional = self._kp * error
        candidate = clamp(self.integral + self._ki * error * self._dt, -self._limit, 0.0)
        if proportional + candidate + self.derivative < -self._limit and error < 0.0:
            # integrating would push u past -U: advance I only up to the value that puts u on -U (never back)
            self.integral = min(-self._limit - proportional - self.derivative, self.integral)
        else:
            self.integral = candidate
        self.output = clamp(proportional + self.integral + self.derivative, -self._limit, 0.0)
        return self.output


class SlipController:
    """Both rear wheels' slip PIDs, gated by traction detection."""

    def __init__(self, params: ControlParams, *, dt: float = 0.005) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        self.params = params
        self.dt = dt
        slip = params.slip_controller
        self._throttle_threshold = slip.throttle_threshold
        self._min_speed = slip.min_speed
        self.left = WheelSlipPid(slip, dt=dt)
        self.right = WheelSlipPid(slip, dt=dt)
        self.held_steps = 0  # steps frozen by a non-finite or invalid input (last output held)
        self.last = SlipControl(slip_ratio_reference=slip.slip_ratio_reference, voltage_correction_left=0.0,
                                voltage_correction_right=0.0)

    def set_dt(self, dt: float) -> None:
        """The step [s] of the next :meth:`step`: a measured period (``sync.policy latest``, bounded) instead of
        the configured one; both PIDs' I and D integrate over it (module docstring), their state kept."""
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite time step, got {dt!r}")
        self.dt = dt
        self.left.set_dt(dt)
        self.right.set_dt(dt)

    def reset(self) -> None:
        self.left.reset()
        self.right.reset()
        self.last = SlipControl(slip_ratio_reference=self.left.reference, voltage_correction_left=0.0,
                                voltage_correction_right=0.0)

    def _wheel(self, pid: WheelSlipPid, slip: float, traction_phase: bool) -> float:
        if traction_phase and slip >= 0.0:
            return pid.step(slip)
        pid.reset()
        return 0.0

    def step(self, traction: TractionEstimate, driver: DriverInput) -> SlipControl:
        """One control step of the traction control (paper Fig. 4): both rear wheels' slip PIDs, gated.

        Parameters
        ----------
        traction : TractionEstimate
            ``slip_ratio_left``, ``slip_ratio_right`` lambda [-] (eq. 19, from the torque observer),
            ``vehicle_speed`` [m/s] (gates the PIDs below ``min_speed``) and ``valid``.
        driver : DriverInput
            ``throttle`` [-] in [0, 1]: a PID is active only above ``throttle_threshold``.

        Returns
        -------
        SlipControl
            ``slip_ratio_reference`` lambda_ref [-] and ``voltage_correction_left/right`` [V] (<= 0, cuts drive;
            0 for an inactive wheel); the last output again for an invalid or non-finite input (counted in
            :attr:`held_steps`).
        """
        slip_left, slip_right, throttle = traction.slip_ratio_left, traction.slip_ratio_right, driver.throttle
        speed = traction.vehicle_speed
        if not (traction.valid and math.isfinite(slip_left) and math.isfinite(slip_right)
                and math.isfinite(throttle) and math.isfinite(speed)):
            self.held_steps += 1
            return self.last
        traction_phase = throttle > self._throttle_threshold and speed >= self._min_speed
        self.last = SlipControl(
            slip_ratio_reference=self.left.reference,
            voltage_correction_left=self._wheel(self.left, slip_left, traction_phase),
            voltage_correction_right=self._wheel(self.right, slip_right, traction_phase),
        )
        return self.last

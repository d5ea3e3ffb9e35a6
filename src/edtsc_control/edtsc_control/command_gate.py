"""The command gate: the last stage of the integrator, between every control law and the motors.

Whatever the controllers ask, each motor's voltage command leaves the gate inside three documented limits,
applied in this order (a later limit wins where two disagree, so the hardware limit is the last word):

1. **Correction bound**, scheduled on speed: the stability and traction corrections may move a command from the
   driver's differential command V_diff by at most Z(v) I_corr(v), i.e. by the voltage that drives I_corr(v)
   of steady-state current at the vehicle speed v (Z(v): the integrator's volts per ampere). I_corr(v) is
   interpolated linearly in ``correction_current_limits`` over ``correction_current_speeds`` (held beyond the
   ends), so a car may be allowed large corrections at low speed and gentler ones at 100 km/h.
2. **Slew limit**: |V_k - V_k-1| <= ``max_voltage_step`` per control step, against the gate's own last output.
3. **Inverter current limit** in the voltage command: by the motor model (eq. 1 at steady state,
   I = (V - K_b omega_m) / R), |I| <= I_max means
   V in [K_b omega_m - R I_max, K_b omega_m + R I_max] at the measured shaft speed omega_m; then the supply
   limit |V| <= V_supply.

A non-finite input never passes: a non-finite command or V_diff is replaced by the zero-torque command
K_b omega_m (no current), and with a non-finite shaft speed the last output is held (before any output: the
differential command, whose driver demand is the back-EMF of the measured shaft speeds, else 0 V, the one
zero-torque command of a car at rest, when nothing is known). Each limit that binds is reported in
:class:`GateFlags` (``/control/fis``, its ``gate_limits`` bits :attr:`GateFlags.bits`), and counted.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

from edtsc_common.scalar import clamp
from edtsc_control.params import ControlParams

__all__ = ["CommandGate", "GateFlags", "GateLimits"]


@dataclass(frozen=True)
class GateLimits:
    """The gate's limits (config ``gate.*`` and ``motor.*``; units in the field comments)."""

    max_voltage_step: float  # [V] per control step
    correction_current_speeds: tuple[float, ...]  # [m/s] breakpoints, increasing
    correction_current_limits: tuple[float, ...]  # [A] I_corr at each breakpoint, >= 0
    max_current: float  # [A] I_max of the inverter
    back_emf_constant: float  # [V s/rad] K_b (mechanical)
    resistance: float  # [ohm] R
    supply_voltage: float  # [V]

    @classmethod
    def from_params(cls, params: ControlParams) -> GateLimits:
        """The limits of config ``gate.*`` and ``motor.*`` (:class:`~edtsc_control.params.ControlParams`)."""
        gate, motor = params.gate, params.motor
        return cls(max_voltage_step=gate.max_voltage_step, correction_current_speeds=gate.correction_current_speeds,
                   correction_current_limits=gate.correction_current_limits, max_current=motor.max_current,
                   back_emf_constant=motor.back_emf_mechanical, resistance=motor.resistance,
                   supply_voltage=motor.supply_voltage)

    def __post_init__(self) -> None:
        speeds, limits = self.correction_current_speeds, self.correction_current_limits
        if len(speeds) != len(limits) or not speeds:
            raise ValueError("correction_current_speeds and correction_current_limits need the same length >= 1")
        if any(b <= a for a, b in itertools.pairwise(speeds)):
            raise ValueError("correction_current_speeds must increase")


@dataclass(frozen=True)
class GateFlags:
    """Which limits bound in one step, per motor (left, right)."""

    correction: tuple[bool, bool] = (False, False)
    slew: tuple[bool, bool] = (False, False)
    current: tuple[bool, bool] = (False, False)
    non_finite: bool = False

    @property
    def any(self) -> bool:
        return self.non_finite or any(self.correction + self.slew + self.current)

    @property
    def bits(self) -> int:
        """The flags as FisOutput's ``gate_limits`` bit set (GATE_CORRECTION_LEFT = 1 ... GATE_NON_FINITE = 64)."""
        return (self.correction[0] | self.correction[1] << 1 | self.slew[0] << 2 | self.slew[1] << 3
                | self.current[0] << 4 | self.current[1] << 5 | self.non_finite << 6)

    @classmethod
    def from_bits(cls, bits: int) -> GateFlags:
        """The flags of a ``gate_limits`` bit set (the inverse of :attr:`bits`)."""
        return cls(correction=(bool(bits & 1), bool(bits & 2)), slew=(bool(bits & 4), bool(bits & 8)),
                   current=(bool(bits & 16), bool(bits & 32)), non_finite=bool(bits & 64))


# every flag combination built once: the gate returns one of these per step instead of building a frozen object
_FLAGS = tuple(GateFlags.from_bits(bits) for bits in range(128))
NON_FINITE = 64


def _interpolate(x: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    if x <= xs[0]:
        return ys[0]
    for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:], strict=False):
        if x <= x1:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return ys[-1]


class CommandGate:
    """Applies :class:`GateLimits` to each step's two motor commands (state: the last output).

    Attributes
    ----------
    last : tuple of float
        The last gated command (left, right) [V].
    bound_steps : int
        Steps in which any limit bound.
    """

    def __init__(self, limits: GateLimits) -> None:
        self.limits = limits
        self._window = limits.resistance * limits.max_current  # R I_max [V]
        self._max_step = limits.max_voltage_step  # [V] this step's slew bound (set_dt)
        self.last: tuple[float, float] | None = None
        self.bound_steps = 0

    def set_step_scale(self, scale: float) -> None:
        """A step of ``scale`` control periods (a measured dt over the configured one, ``sync.policy latest``):
        the slew limit ``max_voltage_step`` is a rate per configured period, so this step may move by scale times
        it. 1 restores the configured bound exactly."""
        self._max_step = self.limits.max_voltage_step if scale == 1.0 else self.limits.max_voltage_step * scale

    def correction_limit(self, speed: float, volts_per_ampere: float) -> float:
        """Z(v) I_corr(v) [V]: the largest correction allowed at vehicle speed ``speed`` [m/s]."""
        lim = self.limits
        return volts_per_ampere * _interpolate(abs(speed), lim.correction_current_speeds,
                                               lim.correction_current_limits)

    def step(self, command: tuple[float, float], differential: tuple[float, float],
             motor_speed: tuple[float, float], *, speed: float, volts_per_ampere: float,
             ) -> tuple[tuple[float, float], GateFlags]:
        """Gate one step.

        Parameters
        ----------
        command : (2,) tuple of float
            The integrator's command (left, right) [V].
        differential : (2,) tuple of float
            The driver's differential command V_diff (left, right) [V] (eqs 42-44).
        motor_speed : (2,) tuple of float
            Measured shaft speeds omega_m (left, right) [rad/s].
        speed : float
            Vehicle speed v [m/s] (the schedule's variable).
        volts_per_ampere : float
            Z(v) [ohm].

        Returns
        -------
        tuple
            The gated command (left, right) [V] and the :class:`GateFlags` of the step.
        """
        w0, w1 = motor_speed
        lim = self.limits
        isfinite = math.isfinite
        if not (isfinite(w0) and isfinite(w1) and isfinite(speed)):
            held = self.last
            if held is None:
                finite = all(map(math.isfinite, differential))
                held = (differential[0], differential[1]) if finite else (0.0, 0.0)
                held = (clamp(held[0], -lim.supply_voltage, lim.supply_voltage),
                        clamp(held[1], -lim.supply_voltage, lim.supply_voltage))
                self.last = held
            self.bound_steps += 1
            return held, _FLAGS[NON_FINITE]
        zero_torque = (lim.back_emf_constant * w0, lim.back_emf_constant * w1)
        c0, c1 = command
        d0, d1 = differential
        bits = 0
        if not (isfinite(c0) and isfinite(c1) and isfinite(d0) and isfinite(d1)):
            command = differential = zero_torque
            bits = NON_FINITE
        bound = self.correction_limit(speed, volts_per_ampere)
        step, window, supply, last = self._max_step, self._window, lim.supply_voltage, self.last
        out = [0.0, 0.0]
        for i in (0, 1):  # plain comparisons: this runs every 5 ms in the integrator's node
            v, d, z = command[i], differential[i], zero_torque[i]
            c = d - bound if v < d - bound else d + bound if v > d + bound else v
            if c != v:
                bits |= 1 << i
            s = c
            if last is not None:
                low, high = last[i] - step, last[i] + step
                s = low if c < low else high if c > high else c
                if s != c:
                    bits |= 4 << i
            g = z - window if s < z - window else z + window if s > z + window else s
            g = -supply if g < -supply else supply if g > supply else g
            if g != s:
                bits |= 16 << i
            out[i] = g
        self.last = (out[0], out[1])
        self.bound_steps += bits != 0
        return self.last, _FLAGS[bits]

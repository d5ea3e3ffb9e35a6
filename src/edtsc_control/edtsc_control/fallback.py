"""The fallback chain of the integrator: what the motors get when an input is stale or non-finite (issue 15).

Pure state machine, no rclpy, on the node's clock in integer nanoseconds. Each step it takes the names of the
inputs that are unusable now (stale beyond ``fallback.input_timeout`` by :class:`~edtsc_common.watchdog.
InputWatchdog`, or non-finite), split by what they cost, and the three candidate commands (the controller's,
the differential action's, the zero-torque one), and returns the command the motors get and its level:

======================  =======================================================================================
level                   command
======================  =======================================================================================
``NORMAL`` (0)          the controller's command (run.mode)
``DIFFERENTIAL`` (1)    a yaw, slip or traction input unusable: the differential action alone (mode ``off``)
``ZERO_TORQUE`` (2)     the driver input or the wheel speeds unusable: the torque ramps to zero over
                        ``fallback.zero_torque_ramp_time``: V = V_0 + s (V_entry - V_0), s from 1 to 0 linearly,
                        V_0 the back-EMF (zero current, :mod:`edtsc_control.neutral`), V_entry the command when
                        the level was entered. V - V_0 is what drives current (I = (V - K_b omega_m) / R at
                        steady state), so the torque falls linearly, whatever the speed does meanwhile.
``RECOVERY`` (3)        the causes have been gone for ``fallback.recovery_time``: the command moves from the
                        fallback's toward the target level's (the controller's, or the differential action's
                        if a level-1 cause remains) by at most ``fallback.recovery_rate`` dt per step, then
                        the target level holds. A new cause interrupts it at once.
======================  =======================================================================================

A cause acts in the step it is seen (escalation is immediate, so a level is reached in the step its input goes
stale: the watchdog's timeout plus at most one period); a level is left only by recovery, never by a jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from edtsc_common.params import ParamGroup, spec

__all__ = ["FallbackChain", "FallbackLevel", "FallbackParams"]

Pair = tuple[float, float]


class FallbackLevel(IntEnum):
    """The chain's states (module docstring); the value is what /diagnostics reports as ``fallback_level``."""

    NORMAL = 0
    DIFFERENTIAL = 1
    ZERO_TORQUE = 2
    RECOVERY = 3


@dataclass(frozen=True)
class FallbackParams(ParamGroup):
    """The fallback chain and the integrator's input watchdog (prefix ``fallback``, config/control.yaml)."""

    input_timeout: float = spec("s", gt=0.0)  # an input older than this is stale
    zero_torque_ramp_time: float = spec("s", gt=0.0)  # level 2: current from its entry value to zero
    recovery_time: float = spec("s", ge=0.0)  # causes gone this long before recovery starts
    recovery_rate: float = spec("V/s", gt=0.0)  # slew of the command back to the controller's

    @property
    def input_timeout_ns(self) -> int:
        return round(self.input_timeout * 1e9)


def _toward(value: float, target: float, step: float) -> float:
    return target if abs(target - value) <= step else value + math.copysign(step, target - value)


class FallbackChain:
    """The chain's state and its step (module docstring).

    Parameters
    ----------
    params : FallbackParams
    dt : float
        Control period [s] (the recovery slew per step is ``recovery_rate`` dt).

    Attributes
    ----------
    level : FallbackLevel
        The level of the last step.
    causes : tuple of str
        The inputs that were unusable in the last step (empty when none).
    """

    def __init__(self, params: FallbackParams, *, dt: float) -> None:
        self.params = params
        self._ramp_ns = round(params.zero_torque_ramp_time * 1e9)
        self._recovery_ns = round(params.recovery_time * 1e9)
        self._max_step = params.recovery_rate * dt  # [V] per step while recovering
        self.level = FallbackLevel.NORMAL
        self.causes: tuple[str, ...] = ()
        self._entered_ns = 0  # when ZERO_TORQUE was entered
        self._entry_excess: Pair = (0.0, 0.0)  # V_entry - V_0 per motor at that moment [V]
        self._clear_since: int | None = None  # first step with fewer causes than the current level's
        self._last: Pair | None = None  # the last output [V]

    def set_dt(self, dt: float) -> None:
        """A measured step dt [s]: the recovery slew over it is ``recovery_rate`` dt."""
        self._max_step = self.params.recovery_rate * dt

    def step(self, now_ns: int, *, level1: tuple[str, ...], level2: tuple[str, ...], controller: Pair | None,
             differential: Pair | None, neutral: Pair) -> Pair:
        """The command of one step (left, right) [V].

        Parameters
        ----------
        now_ns : int
            The node's clock [ns].
        level1, level2 : tuple of str
            Names of the unusable inputs that cost level 1 (yaw, slip, traction) and level 2 (driver, wheels).
        controller : (2,) tuple of float or None
            The controller's command in run.mode [V] (None when it cannot be computed).
        differential : (2,) tuple of float or None
            The differential action alone (mode off) [V] (None without a usable driver input).
        neutral : (2,) tuple of float
            The zero-torque command V_0 = K_b omega_m [V].
        """
        self.causes = (*level2, *level1)
        wanted = (FallbackLevel.ZERO_TORQUE if level2 else FallbackLevel.DIFFERENTIAL if level1
                  else FallbackLevel.NORMAL)
        last = self._last if self._last is not None else (controller or differential or neutral)
        if wanted == FallbackLevel.ZERO_TORQUE and self.level != FallbackLevel.ZERO_TORQUE:
            self._entered_ns = now_ns
            self._entry_excess = (last[0] - neutral[0], last[1] - neutral[1])
            self.level = FallbackLevel.ZERO_TORQUE
        elif wanted == FallbackLevel.DIFFERENTIAL and self.level in (FallbackLevel.NORMAL, FallbackLevel.RECOVERY):
            self.level = FallbackLevel.DIFFERENTIAL
        self._track_recovery(now_ns, wanted)
        target = differential if wanted == FallbackLevel.DIFFERENTIAL else controller
        if self.level == FallbackLevel.RECOVERY and target is not None:
            out = (_toward(last[0], target[0], self._max_step), _toward(last[1], target[1], self._max_step))
            if out == target:
                self.level = wanted
        elif self.level == FallbackLevel.ZERO_TORQUE or target is None:
            out = self._ramp(now_ns, neutral)
        elif self.level == FallbackLevel.DIFFERENTIAL:
            out = differential if differential is not None else self._ramp(now_ns, neutral)
        else:
            out = controller
        self._last = out
        return out

    def _track_recovery(self, now_ns: int, wanted: FallbackLevel) -> None:
        """Start RECOVERY once the causes of the current level have been gone for ``recovery_time``."""
        current = self.level
        below = (current == FallbackLevel.ZERO_TORQUE and wanted != FallbackLevel.ZERO_TORQUE) or (
            current == FallbackLevel.DIFFERENTIAL and wanted == FallbackLevel.NORMAL)
        if not below:
            self._clear_since = None
            return
        if self._clear_since is None:
            self._clear_since = now_ns
        if now_ns - self._clear_since >= self._recovery_ns:
            self.level = FallbackLevel.RECOVERY
            self._clear_since = None

    def _ramp(self, now_ns: int, neutral: Pair) -> Pair:
        """V_0 + s (V_entry - V_0), s = max(0, 1 - (t - t_entry) / ramp_time)."""
        share = max(0.0, 1.0 - (now_ns - self._entered_ns) / self._ramp_ns)
        return neutral[0] + share * self._entry_excess[0], neutral[1] + share * self._entry_excess[1]

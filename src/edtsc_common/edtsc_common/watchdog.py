"""Input watchdog: the age of each input on the node's clock, and which inputs are stale.

Every estimator and controller node keeps one. An input is *fresh* while its last good sample (arrived, and
finite) is younger than its timeout; a sample that arrives non-finite does not refresh it. Ages are measured on
whatever clock the caller passes, in integer nanoseconds: the node's ROS clock, so that sim time (``/clock`` from
a bag player or the SIL) and a car's system time both work (``use_sim_time``).
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["InputWatchdog"]


class InputWatchdog:
    """Tracks the last good sample time of named inputs.

    Parameters
    ----------
    timeouts : mapping of str to int
        Per input, the age [ns] beyond which it counts as stale (> 0).
    start_ns : int
        The clock reading at which watching starts: an input that never arrives is stale one timeout later,
        not at once (a node just started has not missed anything yet).
    """

    def __init__(self, timeouts: Mapping[str, int], *, start_ns: int) -> None:
        for name, timeout in timeouts.items():
            if not timeout > 0:
                raise ValueError(f"timeout of input '{name}' must be > 0 ns, got {timeout!r}")
        self._timeouts = dict(timeouts)
        self._last_good = dict.fromkeys(timeouts, start_ns)
        self.non_finite = dict.fromkeys(timeouts, 0)  # samples that arrived non-finite, per input

    def sample(self, name: str, now_ns: int, *, finite: bool = True) -> None:
        """Record a sample of ``name`` at ``now_ns``; only a finite one refreshes it."""
        if finite:
            self._last_good[name] = now_ns
        else:
            self.non_finite[name] += 1

    def age(self, name: str, now_ns: int) -> int:
        """Nanoseconds since the last good sample of ``name`` (or since watching started)."""
        return now_ns - self._last_good[name]

    def stale(self, now_ns: int) -> tuple[str, ...]:
        """The inputs older than their timeout at ``now_ns``, in the order they were declared."""
        return tuple(name for name, timeout in self._timeouts.items() if now_ns - self._last_good[name] > timeout)

    def set_timeouts(self, timeouts: Mapping[str, int]) -> None:
        """New timeouts [ns] for the inputs watched (a parameter change), their last good samples kept."""
        for name, timeout in timeouts.items():
            if name not in self._timeouts or not timeout > 0:
                raise ValueError(f"timeout of input '{name}': not watched, or not > 0 ns ({timeout!r})")
        self._timeouts.update(timeouts)

    def restart(self, now_ns: int) -> None:
        """Start watching afresh (a node re-activated, a clock that jumped back on a bag loop)."""
        self._last_good = dict.fromkeys(self._timeouts, now_ns)

"""Pairing a node's inputs by header stamp into complete steps: one pure object (no rclpy), used by every
StepNode (edtsc_common.ros_node) and by the offline replay (edtsc_bringup.api.bagdata), like
``message_filters.TimeSynchronizer`` is an object separate from the node.

Policy ``exact`` (the lockstep rule, docs/ARCHITECTURE.md):

- a step is one message of each input with the same header stamp (the 5 ms control step it belongs to); it is
  emitted once, when complete, in stamp order. A message for a stamp already emitted is ignored; a second
  message of an input for a stamp not yet complete replaces the first;
- emitting a stamp drops the incomplete older ones (counted in ``dropped_steps``); beyond ``max_pending``
  incomplete stamps the oldest is forgotten (an input stopped coming; counted too);
- a *previous-step input* (the torque observer's lateral estimate of step k-1) is the message stamped as the
  step emitted last. A step waits for it, except the first (there is none: None). Should it never come (its
  publisher skipped that step, which only happens in a realtime run behind the wall clock), the step goes on as
  soon as that input has a later stamp, with the newest earlier message held (None if there is none). Should its
  publisher be gone (a dead lateral estimator, issue 15), the step goes on once ``PREVIOUS_STEP_PATIENCE``
  complete steps wait behind it, as for a skipped step (the newest earlier message held, consumed with it, so
  the steps after get None: the core's no-input fallback, the torque observer's speed reference without body
  slip), counted per input in ``previous_given_up``. In a lockstep run at most one
  complete step ever waits (the plant publishes step k+1 only after the command of step k), so this never acts
  without a fault;

Notices (``withhold``, lockstep with a fault stage: edtsc_common.fault_wire): a notice says that an input's message
for a stamp will never come. It resolves that input of the stamp: once every input of a stamp has arrived or been
withheld, a ``tolerant`` synchroniser (the node that publishes every period) emits the step with None for the
withheld ones; any other drops the stamp (counted in ``dropped_steps``), as when an input is missing. In this mode
(``period_ns`` set) a previous-step input is the message stamped one period before the step (None if withheld,
or for the first step), whichever step the node computed last: the in-process engine's rule (api/faulted.py).

The outcome is a function of the messages and, only where a rule above says so, of their arrival order.

Policy ``latest`` (realtime and a car, whose drivers stamp each sensor with its own clock reading):

- a step is triggered by a message of the ``trigger`` input (the IMU); a trigger sooner than ``min_period`` after
  the step emitted last only refreshes its sample (an IMU at 400 Hz drives a 200 Hz loop);
- the step takes, of every other input, the sample nearest in stamp to the trigger's (the newest on a tie) among
  the last :data:`LATEST_HISTORY` received: on time that is the newest sample; behind the wall clock (a slow
  step, a burst from the network) it is still the sample of the trigger's own period, not one 15 ms newer.
  An input whose nearest sample is more than ``max_age`` away (either side), or that has none yet, is *stale*:
  the step is not computed on it and is counted, per input, in ``stale_steps``;
- a previous-step input is the newest sample stamped before the trigger and no older than ``max_age`` (else
  None: the core runs without it, as on a first step), so a lost lateral estimator cannot stall the torque
  observer;
- the step's ``dt`` [s] is the stamp difference to the step emitted last, bounded to
  [``min_period``, ``max_dt``] (None on the first step), and a stamp that does not advance is ignored.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["MAX_PENDING_STAMPS", "POLICIES", "PREVIOUS_STEP_PATIENCE", "StampSynchronizer", "Step", "nearest_sample"]

MAX_PENDING_STAMPS = 200  # 1 s of steps; older incomplete stamps are dropped and counted
# exact: complete steps queued behind a lost previous-step input before it is given up. 20 (0.1 s at 200 Hz), not
# 2: a live lateral estimator on a loaded host lags its torque observer by more than two steps in a timed (not
# lockstep) play, and giving it up then changed the estimates (test_play's timed play against the offline replay
# failed at load ~10); a dead one costs 0.1 s of stalled traction estimates, which the integrator's watchdog
# turns into its level-1 fallback after 1.5 periods anyway
PREVIOUS_STEP_PATIENCE = 20
LATEST_HISTORY = 32  # policy latest: samples kept per input (160 ms at 200 Hz)
POLICIES = ("exact", "latest")
_WITHHELD = object()  # a notice's placeholder: this input's message for the stamp will never come


@dataclass(frozen=True)
class Step:
    """One complete step: its header stamp [ns] and every input by name (previous-step inputs included)."""

    stamp: int
    values: dict[str, Any]
    dt: float | None = None  # [s] policy latest: time since the step emitted last, bounded (None: exact, or first)


class StampSynchronizer:
    """Inputs by stamp in, complete steps out (module docstring).

    Parameters
    ----------
    inputs : names of the same-step inputs
    previous_step_inputs : names of the inputs taken from the step emitted last
    policy : ``"exact"`` or ``"latest"``
    max_pending : incomplete stamps held before the oldest is forgotten (exact)
    trigger : the input whose messages trigger a step (latest; default: the first input)
    max_age : int, ns; latest: the largest distance of a sample's stamp from the trigger's
    min_period : int, ns; latest: the shortest time between two steps
    max_dt : int, ns; latest: the upper bound of a step's dt
    period_ns : int, ns, or None; exact: enables notices (:meth:`withhold`) and takes a previous-step input from
        one period before the step
    tolerant : bool; with notices: emit a step with None for its withheld inputs instead of dropping it
    """

    def __init__(self, inputs: Sequence[str], previous_step_inputs: Sequence[str] = (), *, policy: str = "exact",
                 max_pending: int = MAX_PENDING_STAMPS, trigger: str | None = None, max_age: int = 10_000_000,
                 min_period: int = 3_750_000, max_dt: int = 20_000_000, period_ns: int | None = None,
                 tolerant: bool = False) -> None:
        if policy not in POLICIES:
            raise ValueError(f"sync policy {policy!r}: expected one of {', '.join(POLICIES)}")
        overlap = set(inputs) & set(previous_step_inputs)
        if overlap or len(set(inputs)) != len(inputs):
            raise ValueError(f"input names must be unique: {sorted(overlap) or list(inputs)}")
        self.inputs = tuple(inputs)
        self.previous_step_inputs = tuple(previous_step_inputs)
        self.policy = policy
        self.max_pending = max_pending
        self.dropped_steps = 0  # incomplete stamps given up
        self.last_stamp = -1  # the stamp emitted last (-1: none yet)
        self._pending: dict[int, dict[str, Any]] = {}  # stamp -> {input: value} not yet emitted
        # per previous-step input: {stamp: value} not yet used, and the newest stamp seen
        self._held: dict[str, dict[int, Any]] = {name: {} for name in self.previous_step_inputs}
        self._newest: dict[str, int] = {name: -1 for name in self.previous_step_inputs}
        self.previous_given_up = dict.fromkeys(self.previous_step_inputs, 0)  # exact: steps run without it
        self.trigger = trigger if trigger is not None else (self.inputs[0] if self.inputs else None)
        if policy == "latest" and self.trigger not in self.inputs:
            raise ValueError(f"sync trigger {self.trigger!r}: not one of the inputs {list(self.inputs)}")
        self.max_age, self.min_period, self.max_dt = max_age, min_period, max_dt
        self.stale_steps = dict.fromkeys((*self.inputs, *self.previous_step_inputs), 0)  # latest: per input
        self._history: dict[str, deque[tuple[int, Any]]] = {}  # latest: input -> its last samples, stamp order
        if period_ns is not None and policy != "exact":
            raise ValueError("notices (period_ns) need sync policy exact")
        self.period_ns, self.tolerant = period_ns, tolerant
        self._add_input, self._add_previous = {"exact": (self._add_exact, self._add_previous_exact),
                                               "latest": (self._add_latest, self._add_previous_latest)}[policy]

    def add(self, name: str, stamp: int, value: Any) -> list[Step]:
        """One message of input ``name`` stamped ``stamp`` [ns]: the steps it completes, in stamp order."""
        if name in self._held:
            return self._add_previous(name, stamp, value)
        return self._add_input(name, stamp, value)

    def withhold(self, name: str, stamp: int) -> list[Step]:
        """A notice: input ``name``'s message stamped ``stamp`` [ns] will never come (module docstring); the steps
        that resolves, in stamp order."""
        if self.period_ns is None:
            raise RuntimeError("withhold: notices need period_ns (sync policy exact)")
        if name in self._held:
            return self._add_previous_exact(name, stamp, _WITHHELD)
        return self._add_exact(name, stamp, _WITHHELD)

    # --- policy exact ---------------------------------------------------------------------------------------
    def _add_exact(self, name: str, stamp: int, value: Any) -> list[Step]:
        if stamp <= self.last_stamp:
            return []  # a late duplicate of a step already emitted
        if name not in self.inputs:
            raise KeyError(f"{name}: not an input of this synchroniser")
        slot = self._pending.setdefault(stamp, {})
        slot[name] = value
        if len(slot) < len(self.inputs):
            if len(self._pending) > self.max_pending:  # an input stopped coming: forget its oldest steps
                del self._pending[min(self._pending)]
                self.dropped_steps += 1
            return []
        if self.period_ns is not None:
            return self._ready_by_period()
        if self.previous_step_inputs:
            return self._ready()
        del self._pending[stamp]
        return [self._emit(stamp, slot)]

    def _add_previous_exact(self, name: str, stamp: int, value: Any) -> list[Step]:
        if stamp < self.last_stamp:
            return []  # older than the step it could still serve
        held = self._held[name]
        held[stamp] = value
        if len(held) > self.max_pending:  # the same-step inputs stopped coming: keep the newest only
            del held[min(held)]
        if stamp > self._newest[name]:
            self._newest[name] = stamp
        return self._ready() if self.period_ns is None else self._ready_by_period()

    def _ready_by_period(self) -> list[Step]:
        """Notices mode: every resolved stamp in order, while its previous-step inputs (one period back) are
        resolved; a stamp with a withheld input is dropped unless ``tolerant`` (module docstring)."""
        width = len(self.inputs)
        steps: list[Step] = []
        for stamp in sorted(s for s, slot in self._pending.items() if len(slot) == width):
            previous = self._previous_by_period(stamp)
            if previous is None:
                break  # awaited: a later resolved stamp waits behind it, as in _ready
            slot = self._pending.pop(stamp)
            if any(value is _WITHHELD for value in slot.values()) and not self.tolerant:
                self.dropped_steps += 1
                continue
            values = {name: (None if value is _WITHHELD else value) for name, value in slot.items()}
            values.update(previous)
            steps.append(self._emit(stamp, values))
        return steps

    def _previous_by_period(self, stamp: int) -> dict[str, Any] | None:
        """{name: the message stamped one period before ``stamp``, None if withheld or before the first step},
        or None while one is awaited."""
        before = stamp - self.period_ns
        values: dict[str, Any] = {}
        for name in self.previous_step_inputs:
            held = self._held[name]
            if before < 0:
                values[name] = None
            elif before in held:
                value = held[before]
                values[name] = None if value is _WITHHELD else value
            else:
                return None
        for name in self.previous_step_inputs:
            held = self._held[name]
            for old in [s for s in held if s < before]:
                del held[old]
        return values

    def _ready(self) -> list[Step]:
        """The oldest complete step, then the next, while their previous-step inputs are there."""
        width = len(self.inputs)
        steps: list[Step] = []
        while True:
            complete = [s for s, slot in self._pending.items() if len(slot) == width]
            if not complete:
                return steps
            # with PREVIOUS_STEP_PATIENCE complete steps queued behind it, the awaited previous-step input is
            # lost (its publisher stopped): the step goes on without it (module docstring, issue 15)
            previous = self._previous_values(give_up=len(complete) >= PREVIOUS_STEP_PATIENCE)
            if previous is None:
                return steps  # a previous-step input of the last emitted step is still on its way
            stamp = min(complete)
            slot = self._pending.pop(stamp)
            slot.update(previous)
            steps.append(self._emit(stamp, slot))

    def _previous_values(self, *, give_up: bool = False) -> dict[str, Any] | None:
        """{name: the message of the last emitted step (None before the first)}, or None while one is awaited
        (``give_up``: None for an awaited one instead, counted in ``previous_given_up``)."""
        last = self.last_stamp
        values: dict[str, Any] = {}
        for name in self.previous_step_inputs:
            held = self._held[name]
            if last < 0:
                values[name] = None
            elif last in held:
                values[name] = held[last]
            elif self._newest[name] > last:  # that step was skipped upstream: the newest older one
                older = [s for s in held if s < last]
                values[name] = held[max(older)] if older else None
            elif give_up:  # as for a skipped step: the newest earlier one held, once; then None
                older = [s for s in held if s < last]
                values[name] = held[max(older)] if older else None
                self.previous_given_up[name] += 1
            else:
                return None
            for old in [s for s in held if s < last]:
                del held[old]
        return values

    # --- policy latest --------------------------------------------------------------------------------------
    def _add_latest(self, name: str, stamp: int, value: Any) -> list[Step]:
        if name not in self.inputs:
            raise KeyError(f"{name}: not an input of this synchroniser")
        if not self._remember(name, stamp, value) or name != self.trigger or stamp <= self.last_stamp:
            return []
        if self.last_stamp >= 0 and stamp - self.last_stamp < self.min_period:
            return []  # a faster trigger than the control rate: its sample is kept for the next step
        values = self._fresh_values(stamp)
        if values is None:
            return []
        dt = None if self.last_stamp < 0 else min(stamp - self.last_stamp, self.max_dt) * 1e-9
        self.last_stamp = stamp
        return [Step(stamp, values, dt)]

    def _add_previous_latest(self, name: str, stamp: int, value: Any) -> list[Step]:
        self._remember(name, stamp, value)
        return []

    def _remember(self, name: str, stamp: int, value: Any) -> bool:
        """Keep a sample in its input's history; False for one older than the newest held (arrived late)."""
        history = self._history.setdefault(name, deque(maxlen=LATEST_HISTORY))
        if history and stamp < history[-1][0]:
            return False
        history.append((stamp, value))
        return True

    def _fresh_values(self, stamp: int) -> dict[str, Any] | None:
        """Every input's sample for a step at ``stamp``; None (the step is counted stale) if one is stale."""
        values: dict[str, Any] = {}
        stale = False
        for name in self.inputs:
            nearest = nearest_sample(self._history.get(name, ()), stamp)
            if nearest is None or abs(stamp - nearest[0]) > self.max_age:
                self.stale_steps[name] += 1
                stale = True
            else:
                values[name] = nearest[1]
        if stale:
            self.dropped_steps += 1
            return None
        for name in self.previous_step_inputs:
            before = next((s for s in reversed(self._history.get(name, ())) if s[0] < stamp), None)
            fresh = before is not None and stamp - before[0] <= self.max_age
            values[name] = before[1] if fresh else None
            if name in self._history and not fresh:
                self.stale_steps[name] += 1
        return values

    def _emit(self, stamp: int, values: dict[str, Any]) -> Step:
        for old in [s for s in self._pending if s < stamp]:
            del self._pending[old]
            self.dropped_steps += 1
        self.last_stamp = stamp
        return Step(stamp, values)


def nearest_sample(history: Sequence[tuple[int, Any]], stamp: int) -> tuple[int, Any] | None:
    """The (stamp, value) of ``history`` (stamps ascending, as ``_remember`` keeps them) nearest ``stamp``: of two
    equally near, the newer; of samples with the same stamp, the first received; None for an empty history.

    The same choice as ``min(history, key=lambda s: (abs(s[0] - stamp), -s[0]))`` (tested against it), found by
    walking back from the newest sample until the distance grows: a step's stamp is near the newest samples, so
    this reads a few of the 32 instead of all of them, on every step of every input."""
    best = None
    best_key = None
    for sample in reversed(history):
        key = (abs(sample[0] - stamp), -sample[0])
        if best_key is not None and key[0] > best_key[0]:
            break  # older samples only get farther: the stamps ascend
        if best_key is None or key <= best_key:  # <=: of equal stamps, the earlier received wins, as min's first
            best, best_key = sample, key
    return best


"""A parameter change applied to a running core without resetting its state (``ros2 param set`` between steps).

The cores derive their constants from their parameters in ``__init__`` (gains copied into attributes, filter
coefficients, limits, the FIS's membership tables) and keep their run state in other attributes (integrals,
filter memories, the RLS's theta and P, the observers' estimates, held inputs). Which attribute is which is not
declared anywhere, and hand-written ``update_params`` per core would have to list every one of them and be kept
in step with each ``__init__``. :func:`retune` finds them instead, by the definition itself: an attribute is
parameter-derived if and only if a core newly built with the new parameters differs from one newly built with
the old ones in it. Those attributes, and only those, are copied from the new core into the live one; everything
else, every state, stays. Nested parts (a filter, a PID, the RLS, the FIS) are compared attribute by attribute
the same way, so a filter keeps its memory while its coefficients change.

Rules of the comparison (:func:`_same`): identity, ``==``, NaN equal to NaN (a pristine core holds NaNs as "not
yet": they are state), numpy arrays element-wise, bound methods by their function (each core's own methods
differ by ``self`` only), tuples and lists element-wise. Frozen and plain dataclasses (parameter groups, the
held messages) are values: replaced whole, never mutated (a held message may be shared with a caller).

What it cannot do, and where a rebuild is still right: a change of the core's *shape*, i.e. of which topics
it reads or writes, is refused at run time (core_node.START_UP_KEYS: ``command.interface``, ``scenario.name``).
A changed structural count (``steering_delay_steps``: a delay line's length) is applied as the new count on the
kept history, which fills or trims over the next steps, as a real delay change would.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from typing import Any

import numpy as np

__all__ = ["retune"]

_MISSING = object()


def retune(live: Any, before: Any, after: Any) -> list[str]:
    """Copy into ``live`` every attribute in which ``after`` (a core newly built with the new parameters)
    differs from ``before`` (one newly built with the old ones); returns the dotted attribute paths changed.

    Parameters
    ----------
    live : object
        The running core (its state is kept).
    before, after : object
        Pristine cores of the same type from the old and the new parameters.
    """
    changed: list[str] = []
    _retune(live, before, after, "", changed, set())
    return changed


def _attributes(obj: Any) -> list[str]:
    names = list(getattr(obj, "__dict__", {}))
    for cls in type(obj).__mro__:
        names += [n for n in getattr(cls, "__slots__", ()) if n not in ("__dict__", "__weakref__")]
    return list(dict.fromkeys(names))


def _is_part(value: Any) -> bool:
    """A nested part to compare attribute by attribute (not a value to replace whole)."""
    if value is None or isinstance(value, (bool, int, float, str, bytes, tuple, list, dict, set, frozenset,
                                           np.ndarray)) or dataclasses.is_dataclass(value):
        return False
    if callable(value) and not hasattr(value, "__dict__") and not hasattr(type(value), "__slots__"):
        return False
    return bool(_attributes(value)) and type(value).__module__.startswith("edtsc_")


def _retune(live: Any, before: Any, after: Any, prefix: str, changed: list[str], seen: set[int]) -> None:
    if id(live) in seen:  # a part shared by two owners (the axle loads of the hand-over and the estimator)
        return
    seen.add(id(live))
    for name in _attributes(after):
        old, new = getattr(before, name, _MISSING), getattr(after, name, _MISSING)
        if _same(old, new, before, after):
            continue
        part = getattr(live, name, _MISSING)
        if _is_part(new) and type(old) is type(new) and type(part) is type(new):
            _retune(part, old, new, f"{prefix}{name}.", changed, seen)
        else:
            setattr(live, name, new)
            changed.append(prefix + name)


def _same(a: Any, b: Any, owner_a: Any = None, owner_b: Any = None) -> bool:
    if a is b:
        return True
    if inspect.ismethod(a) and inspect.ismethod(b):
        return a.__func__ is b.__func__  # the same method of each core (they differ by self only)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        try:
            return bool(np.array_equal(a, b, equal_nan=np.asarray(a).dtype.kind == "f"))
        except TypeError:
            return False
    if isinstance(a, (tuple, list)) and type(a) is type(b):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if _is_part(a) and type(a) is type(b):
        # two pristine parts are the same if every attribute is (their identities differ by construction)
        return all(_same(getattr(a, n, _MISSING), getattr(b, n, _MISSING), a, b) for n in _attributes(b))
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False

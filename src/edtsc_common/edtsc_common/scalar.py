"""Scalar helpers for the 5 ms path.

Why not ``min(max(x, lo), hi)``: on CPython 3.11 the builtins take the generic iterable path even for two
arguments, 90-95 ns a call (measured here: ``min(max(x, lo), hi)`` 186 ns, the conditional below 16 ns, this
function 35 ns). A closed-loop step made about 70 such calls, 5-6 us of a 100 us in-process step.
"""

from __future__ import annotations


def clamp(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)``, bit for bit (ties return the same operand, a NaN x passes through as NaN)."""
    m = lo if lo > x else x  # max(x, lo): the first operand unless the second is strictly greater
    return hi if hi < m else m  # min(m, hi): likewise

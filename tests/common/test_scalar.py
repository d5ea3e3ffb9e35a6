"""edtsc_common.scalar.clamp against the builtins it replaces on the 5 ms path."""

from __future__ import annotations

import itertools
import math
import struct

from edtsc_common.scalar import clamp

VALUES = (-math.inf, -2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 2.0, math.inf, math.nan)


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_clamp_is_min_of_max_bit_for_bit_including_signed_zeros_infinities_and_nan():
    for x, lo, hi in itertools.product(VALUES, repeat=3):
        assert _bits(clamp(x, lo, hi)) == _bits(min(max(x, lo), hi)), (x, lo, hi)

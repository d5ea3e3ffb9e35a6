"""A fixed-bin latency histogram: percentiles of a long realtime run in constant memory and constant time.

The realtime plant records, per step, how long the command took to answer the sensors it published
(``PlantNode``: command arrival minus sensor publish, wall clock). A ten-minute soak holds 120,000 of them; sorting
them for each once-a-second status would cost the plant's timer thread milliseconds. Bins of ``resolution`` up to
``limit`` (one overflow bin above) give every percentile to within one bin in O(bins).
"""

from __future__ import annotations

import math

__all__ = ["LatencyHistogram"]


class LatencyHistogram:
    """Counts of latencies [s] in bins of ``resolution`` [s] from 0 to ``limit`` [s], plus one overflow bin.

    Parameters
    ----------
    resolution : float
        Bin width [s]; a percentile is reported as its bin's upper edge, so it errs high by less than this.
    limit : float
        Upper edge [s] of the last regular bin; larger values count in the overflow bin and read as ``inf``.
    """

    def __init__(self, *, resolution: float = 1e-4, limit: float = 0.05) -> None:
        if not (resolution > 0.0 and limit > resolution):
            raise ValueError(f"LatencyHistogram: need 0 < resolution < limit, got {resolution!r}, {limit!r}")
        self.resolution = resolution
        self._bins = [0] * (math.ceil(limit / resolution) + 1)  # the last one: overflow
        self.count = 0

    def add(self, latency: float) -> None:
        """Count one latency [s] (a negative or non-finite one is a clock fault: counted as overflow)."""
        index = int(latency / self.resolution) if 0.0 <= latency < math.inf else len(self._bins) - 1
        self._bins[min(index, len(self._bins) - 1)] += 1
        self.count += 1

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile [s] (0 < q <= 100) as its bin's upper edge; ``inf`` in the overflow bin,
        ``nan`` with no sample."""
        if self.count == 0:
            return math.nan
        rank = math.ceil(q / 100.0 * self.count)  # the nearest-rank definition
        seen = 0
        for index, n in enumerate(self._bins):
            seen += n
            if seen >= rank:
                return math.inf if index == len(self._bins) - 1 else (index + 1) * self.resolution
        return math.inf

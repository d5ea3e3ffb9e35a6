"""The realtime plant's latency histogram against numpy's nearest-rank percentiles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edtsc_common.latency import LatencyHistogram


def test_percentiles_equal_numpys_nearest_rank_to_within_one_bin():
    rng = np.random.default_rng(3)
    samples = np.concatenate([rng.gamma(4.0, 0.0005, 5000), rng.uniform(0.0, 0.012, 200)])  # [s], a long tail
    histogram = LatencyHistogram(resolution=1e-4, limit=0.05)
    for x in samples:
        histogram.add(float(x))
    assert histogram.count == len(samples)
    for q in (1, 50, 90, 99, 99.9, 100):
        exact = float(np.percentile(samples, q, method="inverted_cdf"))  # the nearest-rank definition
        reported = histogram.percentile(q)
        assert exact <= reported < exact + 1e-4 + 1e-12, (q, exact, reported)  # the bin's upper edge: errs high


def test_beyond_the_limit_negative_or_non_finite_reads_as_infinite_and_empty_as_nan():
    histogram = LatencyHistogram(resolution=1e-3, limit=0.01)
    assert math.isnan(histogram.percentile(50))
    for x in (0.002, 0.5, -1e-3, math.nan):
        histogram.add(x)
    assert histogram.percentile(25) == pytest.approx(0.003)
    assert histogram.percentile(50) == math.inf  # three of four in the overflow bin


def test_a_bin_wider_than_the_range_is_refused():
    with pytest.raises(ValueError, match="resolution"):
        LatencyHistogram(resolution=0.1, limit=0.05)

"""The Tustin first-order low-pass (the Q-filter of eq. 12 and F(s) of eq. 30) against scipy.signal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from edtsc_estimators.filters import FirstOrderLowPass, tustin_lowpass_coefficients

DT = 0.005


@pytest.mark.parametrize("cutoff", [5.0, 20.0, 100.0, 300.0])
def test_coefficients_are_scipy_bilinear_transform(cutoff):
    """The discretisation is exactly the bilinear (Tustin) transform of omega/(s + omega), no pre-warping."""
    num, den, _ = signal.cont2discrete(([cutoff], [1.0, cutoff]), DT, method="bilinear")
    a, b = tustin_lowpass_coefficients(cutoff, DT)
    # y_k = a y_{k-1} + b (u_k + u_{k-1})  <=>  H(z) = b (1 + z^-1) / (1 - a z^-1)
    assert np.allclose(np.ravel(num), [b, b], rtol=1e-12, atol=0.0)
    assert np.allclose(den, [1.0, -a], rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("cutoff", [20.0, 100.0])
def test_response_to_random_input_matches_scipy_dlsim(cutoff):
    u = np.random.default_rng(3).standard_normal(400)
    num, den, _ = signal.cont2discrete(([cutoff], [1.0, cutoff]), DT, method="bilinear")
    _, expected = signal.dlsim((np.ravel(num), den, DT), u)
    f = FirstOrderLowPass(cutoff=cutoff, dt=DT)
    f.reset(0.0)
    got = np.array([f.update(float(x)) for x in u])
    assert np.allclose(got, np.ravel(expected), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("cutoff", [20.0, 100.0, 300.0])
def test_step_response_follows_the_continuous_filter(cutoff):
    """Against scipy.signal.step of omega/(s + omega) at the sample instants.

    Tustin treats the step as rising over the sample before it, so its response leads the continuous one by
    at most b = omega T / (2 + omega T) (at k = 0) and the lead decays with the filter; the steady state is exact.
    """
    n = 400
    t = np.arange(n) * DT
    _, continuous = signal.step(([cutoff], [1.0, cutoff]), T=t)
    f = FirstOrderLowPass(cutoff=cutoff, dt=DT)
    f.reset(0.0)
    discrete = np.array([f.update(1.0) for _ in range(n)])
    error = discrete - continuous
    lead_bound = cutoff * DT / (2.0 + cutoff * DT)
    assert np.all(error >= -1e-12)  # a lead, never a lag
    assert error.max() <= lead_bound + 1e-12
    assert abs(error[t >= 5.0 / cutoff]).max() < 0.01 * lead_bound + 1e-3
    assert discrete[-1] == pytest.approx(1.0, abs=1e-12)


def test_ramp_is_followed_with_exactly_the_continuous_lag():
    """For u = c t the continuous filter settles at y = c (t - 1/omega); Tustin has the same lag exactly."""
    cutoff, slope = 100.0, 3.0
    f = FirstOrderLowPass(cutoff=cutoff, dt=DT)
    f.reset(0.0)
    y = [f.update(slope * k * DT) for k in range(600)]
    assert y[-1] == pytest.approx(slope * (599 * DT - 1.0 / cutoff), rel=1e-12)


def test_unprimed_filter_starts_at_its_first_input_without_transient():
    f = FirstOrderLowPass(cutoff=50.0, dt=DT)
    assert [f.update(2.5) for _ in range(3)] == [2.5, 2.5, 2.5]
    f.reset()
    assert f.update(-1.0) == -1.0


def test_dc_gain_is_one():
    a, b = tustin_lowpass_coefficients(37.0, DT)
    assert 2.0 * b / (1.0 - a) == pytest.approx(1.0, rel=1e-15)
    assert math.isclose(a + 2.0 * b, 1.0, rel_tol=1e-15)


def test_delay_line_returns_the_value_pushed_n_steps_earlier_held_at_the_first_before_that():
    from edtsc_estimators.filters import DelayLine

    assert [DelayLine(0).push(v) for v in (1.0, 2.0)] == [1.0, 2.0]
    two = DelayLine(2)
    assert [two.push(v) for v in (1.0, 2.0, 3.0, 4.0, 5.0)] == [1.0, 1.0, 1.0, 2.0, 3.0]
    two.reset()
    assert two.push(9.0) == 9.0

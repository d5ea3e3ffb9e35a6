"""edtsc tune-control's pieces that need no closed-loop run: the oscillation figure against theory, the Pareto
set, the search-space parser and the constraint bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edtsc_bringup import cli
from edtsc_bringup.api import tune_control as tc
from edtsc_common.errors import ParameterError


def test_oscillation_rms_of_sines_follows_the_boxcar_gain() -> None:
    # error minus its centred n-sample mean: a sine of frequency f keeps 1 - sinc(f n dt) of its amplitude
    dt, n = 0.005, 67  # 0.33 s rounded to an odd number of samples
    t = np.arange(0.0, 20.0, dt)
    for f in (10.0, 4.0):
        e = 0.01 * np.sin(2 * math.pi * f * t)
        gain = 1.0 - np.sinc(f * n * dt)  # numpy's sinc(x) = sin(pi x) / (pi x)
        assert tc.oscillation_rms(e[:]) == pytest.approx(0.01 / math.sqrt(2.0) * abs(gain), rel=0.02)


def test_oscillation_rms_matches_scipy_uniform_filter_away_from_the_ends() -> None:
    from scipy.ndimage import uniform_filter1d

    rng = np.random.default_rng(3)
    e = np.cumsum(rng.normal(size=4000)) * 1e-3 + 0.002 * rng.normal(size=4000)
    interior = slice(100, -100)  # the ends differ by design (mean of the samples that exist)
    reference = e - uniform_filter1d(e, size=67)
    mine = tc.oscillation_rms(e)
    full = math.sqrt(np.mean(reference[interior] ** 2))
    assert mine == pytest.approx(full, rel=0.05)


def test_pareto_keeps_the_feasible_non_dominated_rows() -> None:
    rows = [{"trial": 0, "nominal": 0.5, "robust": 0.5, "feasible": True},
            {"trial": 1, "nominal": 0.4, "robust": 0.6, "feasible": True},
            {"trial": 2, "nominal": 0.6, "robust": 0.6, "feasible": True},   # dominated by 0
            {"trial": 3, "nominal": 0.1, "robust": 0.1, "feasible": False}]  # best, but infeasible
    assert sorted(r["trial"] for r in tc.pareto(rows)) == [0, 1]


def test_space_parser_defaults_and_errors() -> None:
    assert tc.parse_space([], "fis") == tc.DEFAULT_SPACES["fis"]
    assert tc.parse_space(["fis.gain=0.1:0.4", "fis.yaw_rate_error_range=0.05:0.5:log"], "fis") == {
        "fis.gain": (0.1, 0.4, False), "fis.yaw_rate_error_range": (0.05, 0.5, True)}
    for bad in ("fis.gain", "fis.gain=0.4:0.1", "fis.gain=0:1:log", "fis.gain=a:b", "fis.gain=0:1:lin"):
        with pytest.raises(ParameterError, match=r"^--space "):
            tc.parse_space([bad], "fis")


def _figures(**changes: float) -> dict[str, dict[str, float]]:
    base = {"yaw_rate_error_rms": 0.01, "oscillation_rms": 0.003, "path_error_rms": 0.05, "segment_time": 20.0,
            "body_slip_peak_moving_deg": 2.0}
    return {c.label: {**base, **changes} for c in tc.SCENARIOS}


def test_constraints_and_objectives_are_ratios_against_mode_off() -> None:
    off = _figures()
    run = _figures(yaw_rate_error_rms=0.002, oscillation_rms=0.0033, path_error_rms=0.054)
    nominal, robust = tc.objectives(run, off)
    assert nominal == pytest.approx(0.2) and robust == pytest.approx(0.2)
    cons = tc.constraints(run, off)
    assert cons["track.oscillation"] == pytest.approx(0.1)  # 10 % more oscillation than off: violated
    assert cons["dlc40.path_error"] == pytest.approx(1.08 - 1.1)  # within 1.1x: satisfied
    assert "track.path_error" not in cons and cons["track.segment_time"] == 0.0
    assert cons["split_mu.body_slip"] == pytest.approx(2.0 - 10.0)
    assert tc.constraints(_figures(oscillation_rms=math.nan), off)["dlc100.oscillation"] == 1e6


def test_cli_rejects_a_bad_space_with_a_one_line_error(tmp_path, capsys) -> None:
    rc = cli.main(["tune-control", "--out", str(tmp_path / "x"), "--space", "fis.gain=1:0"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("edtsc tune-control: error: --space") and "\n" not in err
    assert not (tmp_path / "x").exists()


def test_the_study_starts_from_the_configured_values_when_they_lie_in_the_space() -> None:
    from edtsc_common.config import load_config

    configured = load_config().values_dict()
    gain, k_i = float(configured["fis.gain"]), float(configured["fis.yaw_integral_gain"])
    space = {"fis.gain": (0.5 * gain, 2.0 * gain, False), "fis.yaw_integral_gain": (0.0, 2.0 * k_i, False)}
    start = tc._defaults_in_space(space, {}, [], "fis")
    assert start == {"fis.gain": gain, "fis.yaw_integral_gain": k_i}
    assert tc._defaults_in_space(space, {"fis.gain": 3.0 * gain}, [], "fis") == {}  # outside: no start trial
    assert tc._defaults_in_space(space, {"fis.gain": 0.7 * gain}, [], "fis")["fis.gain"] == 0.7 * gain  # --set


@pytest.mark.parametrize("mode", ["fis", "independent"])
def test_the_default_search_space_holds_the_defaults(mode: str) -> None:
    # else a re-tune cannot start from the defaults (the sampler's first trial)
    assert tc._defaults_in_space(tc.DEFAULT_SPACES[mode], {}, [], mode)

"""Issue 12's closed-loop targets, in process, against mode ``off`` with the same seed, judged by
/sim/ground_truth's reference yaw rate.

Every figure is computed here from the bags' /sim/ground_truth messages (read with bagio.read_messages), not
from the report: yaw-rate error gamma - gamma_ref, its RMS and peak, the oscillation figure (the error minus its
centred 0.33 s moving average, RMS: the content above ~3 Hz), the worse rear wheel's slip ratio from 1 m/s up,
path lateral error, body slip, and FMVSS 126's yaw-rate ratios. Only the segment time reuses the report's
definition (metrics.segment_time, with the scenario's path length).

Only the targets the defaults meet are asserted; the figures of those they do not meet are in the issue-12
report (docs/CONTROL_DESIGN.md / the helper's report), never as a test that cannot fail.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from edtsc_bringup.api import metrics as m
from edtsc_bringup.api.engine import run_inprocess
from edtsc_bringup.api.report import scenario_geometry
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio import read_messages

pytestmark = pytest.mark.long

DT = 0.005  # [s] control period
CASES = {
    "track": ("track", ()),
    "dlc40": ("dlc40", ()),
    "dlc100": ("dlc100", ()),
    "dlc100_mu0.6": ("dlc100", ("road.mu=0.6",)),
    "dlc40_mu0.4": ("dlc40", ("road.mu=0.4",)),
    "split_mu": ("split_mu", ()),
    "sine_dwell": ("sine_dwell", ()),
}


def _truth(bag: Path) -> dict[str, np.ndarray]:
    msgs = [msg for _, msg in read_messages(bag, ["/sim/ground_truth"])["/sim/ground_truth"]]
    get = {name: np.array([getattr(x, name) for x in msgs], dtype=float)
           for name in ("vx", "yaw_rate", "yaw_rate_reference", "body_slip_angle", "path_lateral_error",
                        "distance", "steering_angle")}
    get["t"] = np.array([x.header.stamp.sec + 1e-9 * x.header.stamp.nanosec for x in msgs])
    slip = np.array([x.slip_ratio for x in msgs], dtype=float)
    get["rear_slip"] = np.maximum(np.abs(slip[:, 2]), np.abs(slip[:, 3]))
    return get


def _oscillation(error: np.ndarray) -> float:
    n = 67  # 0.33 s at 5 ms, odd: centred
    padded = np.pad(error, n // 2, mode="edge")
    average = np.convolve(padded, np.ones(n) / n, mode="valid")
    return float(np.sqrt(np.mean((error - average) ** 2)))


def _figures(bag: Path, scenario: str) -> dict[str, float]:
    g = _truth(bag)
    error = g["yaw_rate"] - g["yaw_rate_reference"]
    moving = np.abs(g["vx"]) >= 1.0
    slip = g["rear_slip"][moving]
    segment, _ = m.segment_time(g["t"], g["distance"], path_length=scenario_geometry(scenario).path_length)
    return {"yaw_rms": float(np.sqrt(np.mean(error**2))), "yaw_peak": float(np.max(np.abs(error))),
            "oscillation": _oscillation(error), "slip_rms": float(np.sqrt(np.mean(slip**2))),
            "slip_peak": float(np.max(slip)), "path_rms": float(np.sqrt(np.mean(g["path_lateral_error"] ** 2))),
            "path_peak": float(np.max(np.abs(g["path_lateral_error"]))), "segment_time": segment,
            "beta_peak_deg": math.degrees(float(np.max(np.abs(g["body_slip_angle"][np.abs(g["vx"]) >= 3.0])))),
            "final_speed": float(g["vx"][-1]), **_fmvss126(g)}


def _fmvss126(g: dict[str, np.ndarray]) -> dict[str, float]:
    """FMVSS 126 S5.2.1/S5.2.2: yaw rate 1.0 s and 1.75 s after the steering's end over the peak yaw rate
    (from the steering's start on). NaN for a run without a steering manoeuvre that ends."""
    steering = np.abs(g["steering_angle"]) > 1e-6
    if not steering.any() or steering[-1]:
        return {"fmvss_1s": math.nan, "fmvss_175s": math.nan}
    first = int(np.argmax(steering))
    last = len(steering) - 1 - int(np.argmax(steering[::-1]))
    t_end = g["t"][last + 1]
    peak = float(np.max(np.abs(g["yaw_rate"][first:])))
    at = {dt: float(np.interp(t_end + dt, g["t"], g["yaw_rate"])) for dt in (1.0, 1.75)}
    return {"fmvss_1s": abs(at[1.0]) / peak, "fmvss_175s": abs(at[1.75]) / peak}


@pytest.fixture(scope="module")
def figures(tmp_path_factory) -> dict[tuple[str, str, int], dict[str, float]]:
    root = tmp_path_factory.mktemp("targets")
    out: dict[tuple[str, str, int], dict[str, float]] = {}

    def run(case: str, mode: str, seed: int) -> dict[str, float]:
        key = (case, mode, seed)
        if key not in out:
            scenario, overrides = CASES[case]
            bag = root / f"{case}-{mode}-{seed}"
            config = run_config(scenario=scenario, mode=mode, seed=seed, overrides=list(overrides))
            assert run_inprocess(config, out=bag).complete
            out[key] = _figures(bag, scenario)
        return out[key]

    out["run"] = run  # type: ignore[index]
    return out


def _reduction(figures, case: str, metric: str, seed: int = 1) -> float:
    run = figures["run"]
    return 100.0 * (1.0 - run(case, "fis", seed)[metric] / run(case, "off", seed)[metric])


# --- the targets the defaults meet (seed 1) ---------------------------------------------------------------------
@pytest.mark.parametrize("case", ["track", "dlc40", "dlc100", "dlc100_mu0.6", "dlc40_mu0.4", "split_mu", "sine_dwell"])
def test_no_oscillation_above_3_hz_beyond_the_baselines(figures, case: str) -> None:
    run = figures["run"]
    assert run(case, "fis", 1)["oscillation"] <= run(case, "off", 1)["oscillation"]


@pytest.mark.parametrize("case", ["dlc40", "dlc100"])
def test_lane_change_yaw_rate_error_peak_reduction_of_at_least_60_percent(figures, case: str) -> None:
    # met on the lane changes: dlc40 74.4 %, dlc100 73.1 % with the gains of the 2026-12-17 re-tune and the
    # observer blend (config/control.yaml, docs/CONTROL_DESIGN.md sections 10 and 15); not on track, 52.1 %
    assert _reduction(figures, case, "yaw_peak") >= 60.0


@pytest.mark.parametrize("case", ["track", "dlc40", "dlc100"])
def test_yaw_rate_error_rms_reduction_of_at_least_70_percent(figures, case: str) -> None:
    # issue 12 asks for 85 %, met on dlc40 only (next test). The defaults reach 77.7 / 90.3 / 82.1 % (track,
    # dlc40, dlc100: docs/CONTROL_DESIGN.md section 15; 74.6 / 86.3 / 77.9 % before the observer blend,
    # 67.7 / 74.2 / 64.5 % before the gyro offset compensation, the feedforward's speed schedule and the re-tunes):
    # a regression guard with a margin, not the target
    assert _reduction(figures, case, "yaw_rms") >= 70.0


def test_dlc40_yaw_rate_error_rms_reduction_of_at_least_85_percent(figures) -> None:
    # the target, met on dlc40 (90.3 % at seed 1, 89.9-90.4 % over seeds 1-10); not on track or dlc100
    assert _reduction(figures, "dlc40", "yaw_rms") >= 85.0


def test_track_segment_time_with_the_fis_is_at_most_the_time_without(figures) -> None:
    # the target. After the observer fix the FIS was 0.2 ms slower (22.81310 s against 22.81291 s); with
    # the yaw controller's speed from the torque observer (the reference no longer 0.5-1.2 % low in the hairpins)
    # it is 1.0 ms faster
    run = figures["run"]
    assert run("track", "fis", 1)["segment_time"] <= run("track", "off", 1)["segment_time"]


def test_dlc100_path_error_rms_at_most_1_1_times_mode_off(figures) -> None:
    run = figures["run"]
    assert run("dlc100", "fis", 1)["path_rms"] <= 1.1 * run("dlc100", "off", 1)["path_rms"]


@pytest.mark.parametrize("case", ["dlc100_mu0.6", "dlc40_mu0.4"])
def test_wet_and_icy_lane_changes_reduce_the_yaw_rate_error_rms_by_60_percent(figures, case: str) -> None:
    assert _reduction(figures, case, "yaw_rms") >= 60.0


def test_the_split_mu_launch_is_held(figures) -> None:
    run = figures["run"]
    fis, off = run("split_mu", "fis", 1), run("split_mu", "off", 1)
    assert off["beta_peak_deg"] > 90.0  # the baseline spins (the test would prove nothing otherwise)
    assert fis["beta_peak_deg"] < 10.0  # no spin
    assert fis["path_peak"] < 0.5  # [m] bounded: the car stays within half a metre of the straight
    assert fis["final_speed"] > 10.0  # [m/s] and it still accelerates (3 m/s^2 and more over 5 s)


def test_sine_with_dwell_passes_fmvss_126(figures) -> None:
    fis = figures["run"]("sine_dwell", "fis", 1)
    assert fis["fmvss_1s"] <= 0.35 and fis["fmvss_175s"] <= 0.20


@pytest.mark.parametrize("case", ["dlc40_mu0.4", "split_mu", "sine_dwell"])
def test_where_the_baseline_loses_the_car_the_fis_keeps_it(figures, case: str) -> None:
    run = figures["run"]
    assert run(case, "off", 1)["beta_peak_deg"] >= 10.0  # the baseline loses it here (|beta| >= 10 deg)
    assert run(case, "fis", 1)["beta_peak_deg"] < 10.0


# --- an option measured against the gyro-only yaw rate (docs/CONTROL_DESIGN.md section 14) ------------------------
@pytest.mark.parametrize("case", ["dlc40", "dlc100"])
def test_a_yaw_integral_that_follows_the_reference_lowers_the_lane_changes_yaw_rate_error(figures, tmp_path,
                                                                                         case: str) -> None:
    # fis.yaw_integral_reference_share 1: the integral no longer carries one corner's wind-up into the next,
    # opposite one. Measured (seed 1) with yaw_controller.yaw_rate_source offset_compensated, the default when
    # it was studied: dlc40 86.3 -> 88.1 %, dlc100 77.9 -> 80.9 % yaw RMS reduction, i.e. the FIS's own error RMS
    # 13 % lower on each, without new oscillation. (On top of today's observer blend it adds nothing: section 14.)
    scenario, overrides = CASES[case]
    gyro = "yaw_controller.yaw_rate_source=offset_compensated"
    out = {}
    for share in (0, 1):
        config = run_config(scenario=scenario, mode="fis", seed=1,
                            overrides=[*overrides, gyro, f"fis.yaw_integral_reference_share={share}"])
        assert run_inprocess(config, out=tmp_path / f"bag{share}").complete
        out[share] = _figures(tmp_path / f"bag{share}", scenario)
    assert out[1]["yaw_rms"] < 0.95 * out[0]["yaw_rms"]
    assert out[1]["oscillation"] <= figures["run"](case, "off", 1)["oscillation"]

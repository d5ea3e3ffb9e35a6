"""--no-bag runs (api/nobag.py) give the report's metrics of the same run through its bag, exactly."""

from __future__ import annotations

import math
from pathlib import Path

from edtsc_bringup.api.nobag import run_in_memory
from edtsc_bringup.api.report import compute_report, run_metrics, scenario_geometry
from edtsc_bringup.api.sim import execute, run_config


def test_metrics_without_a_bag_equal_the_metrics_from_the_bag(tmp_path: Path) -> None:
    # the track from rest: slip from spin-up, and the FIS acting (mode fis), on low friction
    config = run_config(scenario="track", mode="fis", duration=1.5, seed=4, overrides=["road.mu=0.7"])
    result = execute(config, engine="inprocess", out=tmp_path / "bag", quiet=True)
    from_bag = compute_report(bag=tmp_path / "bag")["run"]["metrics"]
    run = run_in_memory(config)
    in_memory = run_metrics(run.series, path_length=scenario_geometry("track").path_length)
    assert run.steps == result.steps == 300
    assert set(in_memory) == set(from_bag)
    for key, value in from_bag.items():
        same = value == in_memory[key] or (isinstance(value, float) and math.isnan(value)
                                           and math.isnan(in_memory[key]))
        assert same, (key, value, in_memory[key])
    assert from_bag["slip_ratio_peak"] > 0.0  # a run that exercised the slip metrics, not an empty one
    assert run.plant_rejected_commands == 0 and run.integrator_rejected_inputs == 0


def test_the_benchs_metrics_check_passes_on_the_same_run_and_fails_on_another(tmp_path: Path) -> None:
    # edtsc bench inprocess's nobag_metrics_equal: true for the same run without a bag, false once a signal differs
    import dataclasses

    from edtsc_bringup.api.bench_inprocess import metrics_equal

    config = run_config(scenario="dlc40", mode="off", duration=1.0, seed=2)
    execute(config, engine="inprocess", out=tmp_path / "bag", quiet=True)
    run = run_in_memory(config)
    assert metrics_equal(tmp_path / "bag", run)
    shifted = dataclasses.replace(run, series=dataclasses.replace(run.series, yaw_rate=run.series.yaw_rate + 1e-9))
    assert not metrics_equal(tmp_path / "bag", shifted)

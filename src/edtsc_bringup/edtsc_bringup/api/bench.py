"""``edtsc bench plant|fis|graph``: benchmark figures, printed as ``name: value`` lines (never timed tests)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

BENCH_SCENARIO = "dlc100"
BENCH_DURATION = 20.0  # [s] sim time


def bench_graph(*, duration: float = BENCH_DURATION) -> dict[str, float]:
    """Real-time factors of a ``duration`` s dlc100 run: ROS graph in lockstep (all processes, recorder on) and
    the in-process engine, measured in the same invocation (the in-process one is the peer of the other)."""
    from edtsc_bringup.api.sim import execute, run_config

    # dlc100's own run ends 2 s after the exit lane (7.5 s): a longer run-out lets the car coast on for the
    # benchmark's 20 s, so the figure covers the stated sim time and not the start-up-heavy first seconds only
    config = run_config(scenario=BENCH_SCENARIO, mode="fis", clock="lockstep", duration=duration,
                        overrides=["scenario.run_out=450.0", f"scenario.duration={duration}"])
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-bench-"))
    try:
        # an untimed 2 s in-process run first, as a benchmark's warm-up round: numba's caches, the allocator's
        # arenas and the page cache are then warm for the timed run (the graph's nodes warm up at start-up too;
        # without it the in-process figure is 4-5 % lower)
        warm_up = run_config(scenario=BENCH_SCENARIO, mode="fis", clock="lockstep", duration=2.0)
        execute(warm_up, engine="inprocess", out=workdir / "warm-up", quiet=True)
        inprocess = execute(config, engine="inprocess", out=workdir / "inprocess", quiet=True)
        lockstep = execute(config, engine="ros", out=workdir / "lockstep", quiet=True)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    figures = {
        "lockstep_realtime_factor": lockstep.realtime_factor,
        "inprocess_realtime_factor": inprocess.realtime_factor,
        "inprocess_over_lockstep": inprocess.realtime_factor / lockstep.realtime_factor,
        "sim_time_s": lockstep.sim_time,
    }
    for name, value in figures.items():
        print(f"{name}: {value:.2f}")
    return figures


def bench_command(target: str) -> int:
    if target == "plant":
        from edtsc_plant.bench import run_plant_benchmark

        run_plant_benchmark()
    elif target == "fis":
        from edtsc_control.bench import run_fis_benchmark

        run_fis_benchmark()
    else:
        bench_graph()
    return 0

"""``edtsc bench inprocess``: the in-process engine against CommonRoad's multi-body model, with and without the bag.

A 20 s dlc100 fis closed loop (the graph benchmark's run, :func:`bench_config`), after an untimed 2 s warm-up run,
twice: with the bag written (:func:`~edtsc_bringup.api.engine.run_inprocess`) and without
(:func:`~edtsc_bringup.api.nobag.run_in_memory`, what ``edtsc sweep --no-bag`` runs). Each run alternates with
the peer (:class:`edtsc_plant.bench.PeerRun`, as ``edtsc bench plant``) in turns of 1 s of sim time, so that both
see the same share of a shared machine's load. Prints

    inprocess_over_peer:        the engine's real-time factor with the bag / the peer's over the same turns
    inprocess_nobag_over_peer:  the same without the bag
    inprocess_cpu_over_peer, inprocess_nobag_cpu_over_peer: the same in this process's CPU time (steps 0-3800
                                against the peer's turns; :class:`_PeerTurns`): on a loaded machine the steadier one
    inprocess_realtime_factor, inprocess_nobag_realtime_factor, peer_realtime_factor (the bag run's turns),
    peer_nobag_realtime_factor (the no-bag run's turns): sim time / wall time
    inprocess_step_us, inprocess_nobag_step_us: wall time per 5 ms control step [us]
    inprocess_cpu_step_us, inprocess_nobag_cpu_step_us: CPU time per step [us]
    nobag_metrics_equal: 1 if every report metric of the no-bag run equals the one read from the bag run's bag
                         (the same signals: NaN equals NaN), else 0
    python_reference_ns_per_op, sim_time_s
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from edtsc_common.bench_reference import python_reference_ns_per_op
from edtsc_common.run import CONTROL_PERIOD

__all__ = ["bench_config", "bench_inprocess", "inprocess_figures"]

BENCH_SCENARIO = "dlc100"
BENCH_DURATION = 20.0  # [s] sim time


def bench_config(duration: float = BENCH_DURATION):
    """The benchmarks' dlc100 fis run over ``duration`` s of sim time."""
    from edtsc_bringup.api.sim import run_config

    # dlc100's own run ends 2 s after the exit lane (7.5 s): a longer run-out lets the car coast on for the
    # benchmark's 20 s, so the figure covers the stated sim time and not the start-up-heavy first seconds only
    return run_config(scenario=BENCH_SCENARIO, mode="fis", clock="lockstep", duration=duration,
                      overrides=["scenario.run_out=450.0", f"scenario.duration={duration}"])


class _PeerTurns:
    """The peer's turn after each of the engine's 1 s of sim time (the engines' ``progress`` hook), timed in wall
    and in this process's CPU time. The CPU time between the first and the last call, less the peer's turns in
    between, is the engine's over the steps in between: a figure the other processes' load moves far less than
    the wall clock (it still slows this one through shared caches and cores)."""

    def __init__(self) -> None:
        from edtsc_plant.bench import CHUNK, PeerRun

        self.peer = PeerRun(dt=0.005)
        self.chunk = CHUNK
        self.wall = 0.0  # [s] the peer's wall time: taken out of the engine's
        self._cpu: list[tuple[float, float]] = []  # per call: (process time at entry, the peer's CPU time) [s]

    def __call__(self, _sim_time: float, _wall: float) -> None:
        cpu, started = time.process_time(), time.perf_counter()
        self.peer.advance(self.chunk)
        self.wall += time.perf_counter() - started
        self._cpu.append((cpu, time.process_time() - cpu))

    @property
    def realtime_factor(self) -> float:
        return self.peer.k * self.peer.dt / self.wall

    @property
    def cpu_realtime_factor(self) -> float:
        """The peer's sim time per CPU second."""
        return self.peer.k * self.peer.dt / sum(c for _, c in self._cpu)

    def engine_cpu_per_step(self) -> float:
        """The engine's CPU time [s] per step between the first and the last call (nan with fewer than two)."""
        if len(self._cpu) < 2:
            return math.nan
        peer_between = sum(c for _, c in self._cpu[:-1])
        return (self._cpu[-1][0] - self._cpu[0][0] - peer_between) / (self.chunk * (len(self._cpu) - 1))


def inprocess_against_peer(config, *, out: Path):
    """The in-process run with its bag at ``out``, the peer in turns with it: (the result with the peer's time
    taken out of its wall time, the peer's turns)."""
    from edtsc_bringup.api.engine import run_inprocess

    turns = _PeerTurns()
    result = run_inprocess(config, out=out, progress=turns)
    return replace(result, wall_time=result.wall_time - turns.wall), turns


def memory_against_peer(config):
    """The no-bag run, the peer in turns with it: (its MemoryRun, wall time without the peer's [s], the peer's
    turns)."""
    from edtsc_bringup.api.nobag import run_in_memory

    turns = _PeerTurns()
    run = run_in_memory(config, progress=turns)
    return run, run.wall_time - turns.wall, turns


def metrics_equal(bag: Path, run) -> bool:
    """Every report metric of the no-bag ``run`` equals the one from ``bag`` (NaN equal to NaN)."""
    from edtsc_bringup.api.report import compute_report, run_metrics, scenario_geometry

    from_bag = compute_report(bag=bag)["run"]["metrics"]
    in_memory = run_metrics(run.series, path_length=scenario_geometry(run.series.scenario).path_length)

    def same(a, b) -> bool:
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))

    return set(from_bag) == set(in_memory) and all(same(v, in_memory[k]) for k, v in from_bag.items())


def inprocess_figures(config, *, workdir: Path) -> dict[str, float]:
    """The module docstring's figures for ``config`` (bags under ``workdir``), without printing."""
    bagged, peer_bagged = inprocess_against_peer(config, out=workdir / "inprocess")
    memory, memory_wall, peer_memory = memory_against_peer(config)
    nobag_factor = memory.steps * CONTROL_PERIOD / memory_wall
    bag_cpu, memory_cpu = peer_bagged.engine_cpu_per_step(), peer_memory.engine_cpu_per_step()
    return {
        "inprocess_over_peer": bagged.realtime_factor / peer_bagged.realtime_factor,
        "inprocess_nobag_over_peer": nobag_factor / peer_memory.realtime_factor,
        "inprocess_cpu_over_peer": CONTROL_PERIOD / bag_cpu / peer_bagged.cpu_realtime_factor,
        "inprocess_nobag_cpu_over_peer": CONTROL_PERIOD / memory_cpu / peer_memory.cpu_realtime_factor,
        "inprocess_realtime_factor": bagged.realtime_factor,
        "inprocess_nobag_realtime_factor": nobag_factor,
        "peer_realtime_factor": peer_bagged.realtime_factor,
        "peer_nobag_realtime_factor": peer_memory.realtime_factor,
        "inprocess_step_us": bagged.wall_time / bagged.steps * 1e6,
        "inprocess_nobag_step_us": memory_wall / memory.steps * 1e6,
        "inprocess_cpu_step_us": bag_cpu * 1e6,
        "inprocess_nobag_cpu_step_us": memory_cpu * 1e6,
        "nobag_metrics_equal": float(memory.steps == bagged.steps and metrics_equal(bagged.bag, memory)),
    }


def warm_up(workdir: Path) -> None:
    """An untimed 2 s in-process run, as a benchmark's warm-up round: numba's caches, the allocator's arenas and
    the page cache are then warm for the timed runs (without it the in-process figure is 4-5 % lower)."""
    from edtsc_bringup.api.sim import execute, run_config

    config = run_config(scenario=BENCH_SCENARIO, mode="fis", clock="lockstep", duration=2.0)
    execute(config, engine="inprocess", out=workdir / "warm-up", quiet=True)


def bench_inprocess(*, duration: float = BENCH_DURATION) -> dict[str, float]:
    """Print and return the module docstring's figures for a ``duration`` s run."""
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-bench-"))
    try:
        warm_up(workdir)
        figures = inprocess_figures(bench_config(duration), workdir=workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    figures["python_reference_ns_per_op"] = python_reference_ns_per_op()
    figures["sim_time_s"] = duration
    for name, value in figures.items():
        print(f"{name}: {value:.3f}")
    return figures

"""Where an in-process step's time goes, stage by stage: a 20 s dlc100 fis run (``edtsc bench inprocess``'s run).

    python tools/profile_inprocess.py [--rounds N] [--mode fis]

Wraps the real engine's calls (the plant's four methods, each core's ``step``, the command check, every CDR
serialiser, the bag's step writer, the StepTiming construction) in timers and prints the wall time per step of
each [us] and its share; "rest" is the loop's own glue (the engine's generator, the per-step dicts and tuples)
plus the wrappers' own call overhead (printed: ~0.1-0.3 us a call, ~30 calls a step). With ``--rounds`` N the
run is repeated and the per-stage minimum over the rounds is printed (the least disturbed by other load), with
``python_reference_ns_per_op`` measured before each round. Runs against whichever tree's ``env.sh`` is sourced
(the old tree's too: it only uses names both have), so two trees can be compared in turns.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import edtsc_bringup.api.engine as engine
from edtsc_bringup.api.sim import run_config
from edtsc_common.bench_reference import python_reference_ns_per_op

CORES = ("torque_observer", "lateral_estimator", "yaw_controller", "slip_controller", "integrator")
PLANT_METHODS = ("sensors", "driver_input", "ground_truth", "step")


def _instrument(acc: dict[str, int]) -> None:
    clock = time.perf_counter_ns

    def timed(name, f):
        def wrapper(*args):
            t = clock()
            result = f(*args)
            acc[name] += clock() - t
            return result
        return wrapper

    build, serializer, recorder, step_timing = (engine.build_closed_loop, engine.FastSerializer, engine.BagRecorder,
                                                engine.StepTiming)
    built = [0]

    def build_timed(values):
        loop = build(values)
        built[0] += 1
        if built[0] % 2 == 0:  # run_inprocess builds a warm-up loop first, then the timed one
            for method in PLANT_METHODS:
                setattr(loop.plant, method, timed(f"plant.{method}", getattr(loop.plant, method)))
            for name in CORES:
                core = loop.core(name)
                core.step = timed(name, core.step)
            loop.command_check.accept = timed("command check", loop.command_check.accept)
        return loop

    class Serializer:
        def __init__(self, *args, **kwargs):
            self.serialize = timed("CDR packing", serializer(*args, **kwargs).serialize)

    class Recorder(recorder):
        def step_writer(self, names):
            return timed("bag writer", super().step_writer(names))

    def timing(**kwargs):
        t = clock()
        result = step_timing(**kwargs)
        acc["StepTiming()"] += clock() - t
        return result

    engine.build_closed_loop, engine.FastSerializer, engine.BagRecorder, engine.StepTiming = (
        build_timed, Serializer, Recorder, timing)


def _wrapper_ns() -> float:
    """One wrapped call's own cost [ns] (a wrapper around a no-op, less the bare no-op call)."""
    acc: dict[str, int] = defaultdict(int)
    clock = time.perf_counter_ns

    def nop():
        return None

    def wrapper():
        t = clock()
        nop()
        acc["x"] += clock() - t
    n = 200_000
    t0 = clock()
    for _ in range(n):
        wrapper()
    wrapped = clock() - t0
    t0 = clock()
    for _ in range(n):
        nop()
    return (wrapped - (clock() - t0)) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--mode", default="fis")
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    acc: dict[str, int] = defaultdict(int)
    _instrument(acc)
    config = run_config(scenario="dlc100", mode=args.mode, clock="lockstep", duration=args.duration,
                        overrides=["scenario.run_out=450.0", f"scenario.duration={args.duration}"])
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-profile-"))
    best: dict[str, float] = {}
    refs = []
    try:
        for r in range(args.rounds):
            refs.append(python_reference_ns_per_op())
            acc.clear()
            result = engine.run_inprocess(config, out=workdir / f"run{r}")
            n = result.steps
            per_step = {k: v / n / 1e3 for k, v in acc.items()}
            per_step["total"] = result.wall_time / n * 1e6
            per_step["rest"] = per_step["total"] - sum(v for k, v in per_step.items() if k != "total")
            for k, v in per_step.items():
                best[k] = min(best.get(k, v), v)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    total = best["total"]
    print(f"steps {n}, rounds {args.rounds}; python_reference_ns_per_op {', '.join(f'{r:.0f}' for r in refs)}; "
          f"wrapper {_wrapper_ns():.0f} ns a call")
    for name, value in sorted(best.items(), key=lambda kv: -kv[1]):
        if name != "total":
            print(f"  {name:20s} {value:7.1f} us  {100 * value / total:5.1f} %")
    print(f"  {'total':20s} {total:7.1f} us a step (per-stage minima: their sum may differ from it)")


if __name__ == "__main__":
    main()

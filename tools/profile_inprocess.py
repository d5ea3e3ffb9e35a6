"""Where an in-process step's time goes, stage by stage: a 20 s dlc100 fis run (``edtsc bench inprocess``'s run).

    python tools/profile_inprocess.py [--rounds N] [--mode fis]

Wraps the real engine's calls (the plant's four methods, each core's ``step``, the command check, every CDR
serialiser, the bag's step writer, the StepTiming construction; inside the plant's step its numba kernels, sensor,
driver and road models) in timers and prints the wall time per step of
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
import edtsc_plant.simulator as simulator
from edtsc_bringup.api.sim import run_config
from edtsc_common.bench_reference import python_reference_ns_per_op

CORES = ("torque_observer", "lateral_estimator", "yaw_controller", "slip_controller", "integrator")
PLANT_METHODS = ("sensors", "driver_input", "ground_truth", "step")
SUB = "  plant.step: "  # the sub-stages' prefix


def _instrument(acc: dict[str, int]) -> None:
    clock = time.perf_counter_ns

    active = [False]  # the global kernels count from the timed loop's construction on (not the warm-up's first call)

    def timed(name, f):
        def wrapper(*args, **kwargs):
            t = clock()
            result = f(*args, **kwargs)
            if active[0]:
                acc[name] += clock() - t
            return result
        return wrapper

    build, serializer, recorder, step_timing = (engine.build_closed_loop, engine.FastSerializer, engine.BagRecorder,
                                                engine.StepTiming)
    built = [0]

    def build_timed(values):
        built[0] += 1
        active[0] = built[0] % 2 == 0
        loop = build(values)
        if active[0]:  # run_inprocess builds a warm-up loop first, then the timed one
            for method in PLANT_METHODS:
                setattr(loop.plant, method, timed(f"plant.{method}", getattr(loop.plant, method)))
            for name in CORES:
                core = loop.core(name)
                core.step = timed(name, core.step)
            loop.command_check.accept = timed("command check", loop.command_check.accept)
            plant = loop.plant  # inside plant.step (its sub-stages; not added into the step's sum)
            for obj, method, name in ((plant._sensor_model, "measure", "sensor model"),
                                      (plant._driver, "step", "driver model"), (plant._road, "mu_at", "road friction")):
                _patch(obj, method, timed(f"{SUB}{name}", getattr(type(obj), method)))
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
    # the plant's numba kernels, as simulator.py calls them (a module global and two model attributes)
    simulator.rk4_advance = timed(f"{SUB}RK4 kernel", simulator.rk4_advance)
    for kernel in ("outputs_into", "reference_into"):
        setattr(simulator.m, kernel, timed(f"{SUB}{kernel} kernel", getattr(simulator.m, kernel)))


def _patch(obj, method: str, timed_function) -> None:
    """``obj.method`` through ``timed_function(obj, ...)`` (the class's function, timed); a class with __slots__
    gets a slot-less subclass holding the timed method (same layout, so the instance's class can be swapped)."""
    def bound(*args, **kwargs):
        return timed_function(obj, *args, **kwargs)
    try:
        setattr(obj, method, bound)
    except AttributeError:
        cls = type(obj)
        obj.__class__ = type(cls.__name__, (cls,), {"__slots__": (), method: timed_function})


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
            per_step["rest"] = per_step["total"] - sum(v for k, v in per_step.items()
                                                       if k != "total" and not k.startswith(SUB))
            inner = sum(v for k, v in per_step.items() if k.startswith(SUB))
            per_step[f"{SUB}the rest (Python)"] = per_step.get("plant.step", 0.0) - inner
            for k, v in per_step.items():
                best[k] = min(best.get(k, v), v)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    total = best["total"]
    print(f"steps {n}, rounds {args.rounds}; python_reference_ns_per_op {', '.join(f'{r:.0f}' for r in refs)}; "
          f"wrapper {_wrapper_ns():.0f} ns a call")
    for name, value in sorted(best.items(), key=lambda kv: -kv[1]):
        if name != "total" and not name.startswith(SUB):
            print(f"  {name:20s} {value:7.1f} us  {100 * value / total:5.1f} %")
    for name, value in sorted(best.items(), key=lambda kv: -kv[1]):
        if name.startswith(SUB):
            print(f"  {name:40s} {value:7.1f} us  {100 * value / total:5.1f} %")
    print(f"  {'total':20s} {total:7.1f} us a step (per-stage minima: their sum may differ from it)")


if __name__ == "__main__":
    main()

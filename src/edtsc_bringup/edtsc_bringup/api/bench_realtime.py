"""``edtsc bench realtime``: does the realtime ROS graph hold 200 Hz on this host? (issue 16, section 2)

Runs the realtime graph (the plant's 200 Hz wall-clock timer, the recorder on) in four shapes, one after the
other: seven processes and the composed stack (``--compose stack``), each with ordinary scheduling and with the
control path SCHED_FIFO (``--rt-priority``). Per shape it prints, from the bag and the plant's last status:

- missed deadlines [%] over the whole run, and after the first second (start-up: the first commands follow once
  the graph's first step has gone round);
- the command latency p50 / p99 [ms]: the plant's sensors out -> the command answering them in (wall clock,
  ``PlantNode``'s histogram); the issue's "half a period" target is p99 <= 2.5 ms;
- the plant's command age p99 [ms] (StepTiming.command_age: how long the applied command waited for the tick);
- CPU ms per 5 ms step per process, and their sum over the period: the share of one core the graph needs.

A deadline statistic is this host's at this moment: the run prints ``python_reference_ns_per_op`` beside it,
and the CPU per step is what to scale by it (README, Performance). A skidpad, lap after lap (as the soak test),
so that any ``--seconds`` is one steady manoeuvre.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

from edtsc_common import topics
from edtsc_common.bench_reference import python_reference_ns_per_op
from edtsc_common.run import CONTROL_PERIOD

__all__ = ["bench_realtime", "realtime_figures"]

SKIDPAD_LAP_S = 6.0  # [s] a little less than one skidpad lap at its speed: laps enough for any duration


def realtime_figures(bag: Path) -> dict[str, float]:
    """Missed deadlines [%] (all, after the first second), latency p50/p99 and command age p99 [ms] of a
    realtime bag."""
    import numpy as np

    from edtsc_bringup.bagio import read_messages

    messages = read_messages(bag, [topics.STEP_TIMING.name, topics.DIAGNOSTICS.name])
    timing = [m for _, m in messages[topics.STEP_TIMING.name]]
    settled = timing[round(1.0 / CONTROL_PERIOD):]
    ages = np.array([m.command_age for m in timing if m.command_age >= 0.0]) * 1e3
    plant = [s for _, d in messages[topics.DIAGNOSTICS.name] for s in d.status if s.name == "plant"]
    values = {v.key: v.value for v in plant[-1].values} if plant else {}
    return {"steps": len(timing),
            "missed_pct": 100.0 * sum(m.deadline_missed for m in timing) / max(len(timing), 1),
            "missed_after_1s_pct": 100.0 * sum(m.deadline_missed for m in settled) / max(len(settled), 1),
            "latency_p50_ms": float(values.get("command_latency_p50_ms", "nan")),
            "latency_p99_ms": float(values.get("command_latency_p99_ms", "nan")),
            "age_p99_ms": float(np.percentile(ages, 99)) if ages.size else math.nan}


def _one_run(seconds: float, compose: str, priority: int, workdir: Path) -> tuple[dict[str, float], dict[str, float]]:
    from edtsc_bringup.api.bench import ChildCpuSampler
    from edtsc_bringup.api.graph import run_graph
    from edtsc_bringup.api.sim import run_config

    laps = math.ceil(seconds / SKIDPAD_LAP_S) + 1
    config = run_config(scenario="skidpad", mode="fis", clock="realtime", duration=seconds,
                        overrides=[f"scenario.circle_laps={laps}", f"scenario.duration={seconds + 5.0}"])
    out = workdir / f"{compose}-{priority}"
    with ChildCpuSampler() as sampler:
        result = run_graph(config, out=out, progress=lambda _sim, _wall: sampler.mark(), compose=compose,
                           realtime_priority=priority)
    cpu = {name: s * 1e3 / result.steps for name, s in sorted(sampler.cpu_seconds().items())}
    figures = realtime_figures(result.bag)
    shutil.rmtree(out, ignore_errors=True)
    return figures, cpu


def bench_realtime(*, seconds: float = 20.0, priority: int = 50,
                   shapes: Sequence[tuple[str, str, bool]] | None = None) -> list[dict[str, object]]:
    """Print (and return) the figures of each shape (label, compose, SCHED_FIFO) for ``seconds`` of realtime."""
    from edtsc_common.errors import GraphError

    shapes = shapes or (("seven processes", "none", False), ("composed", "stack", False),
                        (f"seven processes, SCHED_FIFO {priority}", "none", True),
                        (f"composed, SCHED_FIFO {priority}", "stack", True))
    print(f"realtime skidpad, mode fis, {seconds:g} s per run, recorder on; "
          f"python_reference_ns_per_op {python_reference_ns_per_op():.0f} (quiet x86-64 core: 25-40)")
    print(f"{'shape':34s} {'missed %':>9s} {'after 1 s':>9s} {'lat p50':>8s} {'lat p99':>8s} {'age p99':>8s}"
          f" {'CPU/step':>9s}  CPU ms per step per process")
    rows: list[dict[str, object]] = []
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-bench-rt-"))
    try:
        for label, compose, fifo in shapes:
            try:
                figures, cpu = _one_run(seconds, compose, priority if fifo else 0, workdir)
            except GraphError as exc:
                print(f"{label:34s} not run: {exc}")
                continue
            total = sum(cpu.values())
            print(f"{label:34s} {figures['missed_pct']:9.2f} {figures['missed_after_1s_pct']:9.2f} "
                  f"{figures['latency_p50_ms']:8.1f} {figures['latency_p99_ms']:8.1f} {figures['age_p99_ms']:8.2f} "
                  f"{total:9.2f}  " + ", ".join(f"{n} {ms:.2f}" for n, ms in cpu.items()))
            rows.append({"shape": label, **figures, "cpu_ms_per_step": cpu,
                         "cpu_over_period": total / (CONTROL_PERIOD * 1e3)})
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return rows

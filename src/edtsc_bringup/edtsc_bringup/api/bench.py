"""``edtsc bench plant|fis|graph|estimators|inprocess``: benchmark figures, printed as ``name: value`` lines
(never timed tests).

Every benchmark prints a ratio against a reference measured in the same process run first, then the absolute
figures and ``python_reference_ns_per_op`` (:mod:`edtsc_common.bench_reference`), so a figure means the same on
any machine. ``graph`` prints:

    inprocess_over_peer:     the in-process engine's real-time factor (closed loop, bag written) / CommonRoad's
                             multi-body model's (as ``edtsc bench plant``), the two in turns of 1 s
    inprocess_nobag_over_peer: the same without the bag (``edtsc sweep --no-bag``'s runs); these two and the other
                             in-process figures as ``edtsc bench inprocess`` (api/bench_inprocess.py) prints them
    lockstep_over_inprocess: lockstep graph's real-time factor / the in-process engine's (same cores, same bag)
    lockstep_over_dds_limit: lockstep graph's real-time factor / a bare rclpy chain's with the graph's critical
                             path, its messages and scheduling and no computation (api/bench_chain.py): the
                             transport's limit
    lockstep_realtime_factor, composed_realtime_factor, inprocess_realtime_factor, dds_limit_realtime_factor:
                             sim time / wall time
    composed_over_lockstep:  the composed graph's real-time factor (``--compose stack``: the five core nodes in
                             one process on one executor) / the seven-process graph's, same bag
    composed_over_inprocess: the composed graph's real-time factor / the in-process engine's (issue 16's
                             ``lockstep_over_inprocess`` with composition, target 0.25)
    composed_cpu_over_lockstep_cpu: the same for the CPU time per step of all processes together
    cpu_ms_per_step_<process>, composed_cpu_ms_per_step_<process>: CPU time [ms] per 5 ms step of each process of
                               the lockstep graph (seven processes, composed) during the run (from the plant's
                               release to its last step), and their sum ``_total``
    python_reference_ns_per_op, sim_time_s
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
from pathlib import Path

from edtsc_bringup.api.bench_inprocess import BENCH_DURATION
from edtsc_common.bench_reference import python_reference_ns_per_op

__all__ = ["ChildCpuSampler", "PeriodicSampler", "bench_command", "bench_graph"]

_TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _children_cpu(parent: int, pids=None) -> dict[int, tuple[str, float]]:
    """pid -> (program name, user + system CPU time [s]) of ``parent``'s live child processes (Linux /proc);
    ``pids``: look only at these (a scan of every process costs ~60 us of CPU each, ~5 ms on this host)."""
    out: dict[int, tuple[str, float]] = {}
    candidates = [str(pid) for pid in pids] if pids is not None else [
        entry.name for entry in os.scandir("/proc") if entry.name.isdigit()]
    for pid in candidates:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            if int(fields[1]) != parent:  # fields after the name: state, ppid, ...
                continue
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = [a.decode(errors="replace") for a in f.read().split(b"\0") if a]
        except (OSError, IndexError, ValueError):
            continue  # exited meanwhile
        program = next((Path(a).name for a in argv if not Path(a).name.startswith("python")), "?")
        out[int(pid)] = (program, (int(fields[11]) + int(fields[12])) / _TICKS)  # utime, stime
    return out


class PeriodicSampler:
    """A thread that calls :meth:`sample` every ``period`` s while the context lasts (subclasses say what)."""

    def __init__(self, period: float) -> None:
        self.period = period
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.sample()

    def sample(self) -> None:
        raise NotImplementedError


class ChildCpuSampler(PeriodicSampler):
    """CPU time of this process's children between :meth:`mark` and the end, per program name.

    A thread reads /proc every ``period`` s and keeps each child's last reading, so a child that exits on its own
    (the plant, the recorder) counts up to its last sample, at most ``period`` before its end (a few ms of CPU in
    a run of seconds). Linux only; elsewhere it reports nothing.
    """

    RESCAN_EVERY = 20  # samples between two scans of all of /proc for new children (1 s at the default period)

    def __init__(self, period: float = 0.05) -> None:
        super().__init__(period)
        self._latest: dict[int, tuple[str, float]] = {}
        self._start: dict[int, float] | None = None
        self._samples = 0

    def sample(self, *, rescan: bool = False) -> None:
        """Read the children's CPU times: the known children every period, every process of /proc on every
        RESCAN_EVERY-th call, at :meth:`mark` and while none is known (a scan of /proc cost ~5 ms of CPU here,
        10 % of a core every 50 ms, which the measured graph's share of the cores paid; now ~1 %)."""
        if not os.path.isdir("/proc"):
            return
        self._samples += 1
        rescan = rescan or self._samples % self.RESCAN_EVERY == 1 or not self._latest
        for pid, (name, cpu) in _children_cpu(os.getpid(), None if rescan else self._latest).items():
            known = self._latest.get(pid)
            # an exited child not yet reaped (a zombie) has no command line any more: keep the name it had
            self._latest[pid] = (known[0] if known is not None and name == "?" else name, cpu)

    def mark(self) -> None:
        """The start of the measured interval (the children's CPU so far is start-up, not run)."""
        if self._start is None:
            self.sample(rescan=True)
            self._start = {pid: cpu for pid, (_, cpu) in self._latest.items()}

    def cpu_seconds(self) -> dict[str, float]:
        """Program name -> CPU time [s] since :meth:`mark` (children started later count from 0)."""
        start = self._start or {}
        out: dict[str, float] = {}
        for pid, (name, cpu) in self._latest.items():
            out[name] = out.get(name, 0.0) + cpu - start.get(pid, 0.0)
        return out


def _timed_graph(config, *, out: Path, compose: str) -> tuple[object, dict[str, float]]:
    """One lockstep graph run and its CPU ms per 5 ms step per process (from the plant's release to its end)."""
    from edtsc_bringup.api.graph import run_graph

    with ChildCpuSampler() as sampler:
        launcher_cpu: list[float] = []

        def on_progress(_sim_time: float, _wall: float) -> None:
            sampler.mark()  # first called right after the plant's release
            launcher_cpu.append(time.process_time())

        result = run_graph(config, out=out, progress=on_progress, compose=compose)
    cpu = {name: seconds * 1e3 / result.steps for name, seconds in sorted(sampler.cpu_seconds().items())}
    if len(launcher_cpu) >= 2:  # this process: the launcher's node and the sampler thread
        cpu["launcher"] = (launcher_cpu[-1] - launcher_cpu[0]) * 1e3 / result.steps
    cpu["total"] = sum(cpu.values())
    return result, cpu


def bench_graph(*, duration: float = BENCH_DURATION) -> dict[str, float]:
    """The graph's figures (module docstring) for a ``duration`` s dlc100 run, every reference in this run."""
    from edtsc_bringup.api.bench_chain import run_dds_chain
    from edtsc_bringup.api.bench_inprocess import bench_config, inprocess_figures, warm_up

    config = bench_config(duration)
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-bench-"))
    try:
        # an untimed 2 s in-process run first (bench_inprocess.warm_up; the graph's nodes warm up at start-up too)
        warm_up(workdir)
        inprocess = inprocess_figures(config, workdir=workdir)
        lockstep, cpu = _timed_graph(config, out=workdir / "lockstep", compose="none")
        composed, composed_cpu = _timed_graph(config, out=workdir / "composed", compose="stack")
        chain_steps = lockstep.steps
        chain_wall = run_dds_chain(steps=chain_steps)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    dds_limit = chain_steps * 0.005 / chain_wall
    inprocess_factor = inprocess["inprocess_realtime_factor"]
    figures = {
        "inprocess_over_peer": inprocess.pop("inprocess_over_peer"),
        "inprocess_nobag_over_peer": inprocess.pop("inprocess_nobag_over_peer"),
        "lockstep_over_inprocess": lockstep.realtime_factor / inprocess_factor,
        "lockstep_over_dds_limit": lockstep.realtime_factor / dds_limit,
        "composed_over_lockstep": composed.realtime_factor / lockstep.realtime_factor,
        "composed_over_inprocess": composed.realtime_factor / inprocess_factor,
        "composed_cpu_over_lockstep_cpu": composed_cpu["total"] / cpu["total"],
        "lockstep_realtime_factor": lockstep.realtime_factor,
        "composed_realtime_factor": composed.realtime_factor,
        "dds_limit_realtime_factor": dds_limit,
        **inprocess,  # the in-process runs' other figures (api/bench_inprocess.py)
        **{f"cpu_ms_per_step_{name}": value for name, value in cpu.items()},
        **{f"composed_cpu_ms_per_step_{name}": value for name, value in composed_cpu.items()},
        "python_reference_ns_per_op": python_reference_ns_per_op(),
        "sim_time_s": lockstep.sim_time,
    }
    for name, value in figures.items():
        print(f"{name}: {value:.3f}")
    return figures


def bench_command(*, target: str, seconds: float = 20.0, realtime_priority: int = 50) -> int:
    """The ``edtsc bench`` shell (see cli.py): print one target's figures and its same-run ratios."""
    if target == "realtime":
        from edtsc_bringup.api.bench_realtime import bench_realtime

        bench_realtime(seconds=seconds, priority=realtime_priority)
    elif target == "estimators":
        from edtsc_estimators.bench import run_estimator_benchmark

        run_estimator_benchmark()
    elif target == "plant":
        from edtsc_plant.bench import run_plant_benchmark

        run_plant_benchmark()
    elif target == "fis":
        from edtsc_control.bench import run_fis_benchmark

        run_fis_benchmark()
    elif target == "inprocess":
        from edtsc_bringup.api.bench_inprocess import bench_inprocess

        bench_inprocess()
    else:
        bench_graph()
    return 0

"""The fault matrix (issue 15): each wire fault on dlc100 and track in mode fis, in process, and what it did (and,
with ``--ros``, the ROS engine's rows: api/fault_matrix_ros.py).

One case is the faulted in-process run of ``edtsc sim --engine inprocess --fault SPEC`` (engine._run_faulted),
recorded to a bag (a temporary one unless asked for), and keeps per step the command, the integrator's fallback
level, the car's body slip and path error, and every node's /diagnostics status change; and per topic what each
publisher published (the engine's count, the bag's ``edtsc.published``) against what the bag holds (its MCAP
records, counted with the mcap library). :func:`row` turns that into the matrix's figures; ``edtsc faults
--report`` prints the README table (fault, fallback reached in ms, max |beta|, path error, messages lost).

The expected fallback level of each fault follows from the node graph (node_specs) and the chain's rule
(edtsc_control.fallback): the IMU feeds both estimators and the yaw controller, so losing it (or receiving NaN)
leaves the integrator without yaw, slip and traction inputs: level 1; the driver input and the rear wheel speeds
are the integrator's own level-2 inputs. A biased gyro, a frozen wheel speed and a late motor feedback arrive on
time and finite: nothing can call them stale, and the matrix checks only that the car stays safe under them (a
late feedback's first lag steps are missing: level 1 until it arrives again). A foreign command publisher leaves
every input intact: no fallback; the plant rejects its commands (edtsc_common.command_token).
"""

from __future__ import annotations

import json
import math
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from edtsc_bringup.api.cores import build_closed_loop
from edtsc_bringup.api.engine import _run_faulted, _warm_up
from edtsc_bringup.api.faulted import APPLIED_COMMAND
from edtsc_bringup.bagio import custom_data
from edtsc_common import topics
from edtsc_common.config import load_config
from edtsc_common.faults import parse_fault
from edtsc_common.run import CONTROL_PERIOD

__all__ = ["CASES", "FaultRun", "expected_level", "fault_cases", "format_table", "recorded_counts", "run_case"]

# fault start per scenario [s]: dlc100 inside the double lane change, track in the first corners
START = {"dlc100": 3.0, "track": 8.0}
# the matrix's faults, T filled in per scenario; (spec template, expected fallback level or None: undetectable)
CASES: tuple[tuple[str, int | None], ...] = (
    ("imu.dropout@{T}:0.5", 1),
    ("imu.nan@{T}:0.5", 1),
    ("imu.bias@{T}", None),
    ("wheels.stuck@{T}:0.5", None),
    ("wheels.loss@{T}:0.5:0.3", 2),
    ("feedback.delay@{T}:0.5:20", 1),
    ("driver.burst_loss@{T}:10", 2),
    ("foreign.command@{T}:0.5", None),
)


def fault_cases(scenario: str) -> tuple[tuple[str, int | None], ...]:
    return tuple((template.format(T=START[scenario]), level) for template, level in CASES)


def expected_level(spec: str) -> int | None:
    """The expected fallback level of ``spec``'s fault kind (``node.kill``: of the killed node's case)."""
    from edtsc_bringup.api.fault_matrix_ros import ROS_CASES  # imports this module

    kind = spec.split("@")[0]
    cases = [(t, level) for t, level in (*CASES, *ROS_CASES) if t.split("@")[0] == kind]
    if kind == "node.kill":
        cases = [(t, level) for t, level in cases if t.endswith(":" + parse_fault(spec).node)]
    return cases[0][1]


@dataclass
class FaultRun:
    """One case's record: per step k the command [V], the fallback level, |beta| [rad], path error [m]."""

    scenario: str
    spec: str
    commands: np.ndarray  # (n, 2)
    levels: np.ndarray  # (n,) FallbackLevel values
    body_slip: np.ndarray  # (n,)
    path_error: np.ndarray  # (n,)
    caused: np.ndarray  # (n,) bool: the integrator's fallback chain had a cause (an unusable input) at step k
    withheld: np.ndarray  # (n,) bool: the stage withheld the fault's topic at step k
    statuses: list[tuple[int, str, int, str]] = field(default_factory=list)  # (k, node, level, message)
    lost: dict[str, int] = field(default_factory=dict)  # messages the stage withheld, per topic
    unpublished: dict[str, int] = field(default_factory=dict)  # steps a topic was not published (a core idle)
    recovery_time: float = 0.0  # [s] fallback.recovery_time
    recovery_rate: float = 0.0  # [V/s] fallback.recovery_rate
    published: dict[str, dict[str, int]] = field(default_factory=dict)  # topic -> publisher -> messages published
    recorded: dict[str, int] = field(default_factory=dict)  # topic -> messages in the bag
    rejected_commands: int = 0  # foreign commands the plant rejected (edtsc_common.command_token)
    # (n,) bool: the plant ran step k on its zero-torque command, the step's command lost (edtsc_plant.command_timeout)
    timed_out: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    lost_commands: int = 0  # the plant's count of them
    bag: Path | None = None  # the run's bag, when run_case was given one

    def not_recorded(self) -> dict[str, int]:
        """Per topic, messages published but not in the bag (negative: more in the bag than published)."""
        names = set(self.published) | set(self.recorded)
        counts = {t: sum(self.published.get(t, {}).values()) - self.recorded.get(t, 0) for t in sorted(names)}
        return {t: n for t, n in counts.items() if n}

    @property
    def cause_step(self) -> int:
        """The step the fault becomes a cause: its first step for a value fault (NaN); for a loss, the first
        message of the first run of losses the watchdog sees, i.e. longer than ``fallback.input_timeout``
        (shorter gaps are held by design: at 1.5 periods a single lost message is one)."""
        first = round(parse_fault(self.spec).start / CONTROL_PERIOD)
        if parse_fault(self.spec).kind == "imu.nan":
            return first
        lost = self.withheld
        runs = np.flatnonzero(lost[first:-1] & lost[first + 1:])
        return first + int(runs[0]) if runs.size else first

    def reached_ms(self, level: int) -> float:
        """Time [ms] from :attr:`cause_step` to the first step at ``level`` or above (inf: never)."""
        hits = np.flatnonzero((self.levels >= level) & (self.levels != 3))
        hits = hits[hits >= self.cause_step]
        return (hits[0] - self.cause_step) * CONTROL_PERIOD * 1e3 if hits.size else math.inf

    def recovery_violations(self) -> list[str]:
        """Breaches of the recovery rule: RECOVERY entered before the causes had been gone for
        ``recovery_time``, or a command step above ``recovery_rate`` dt while recovering."""
        wait = round(self.recovery_time / CONTROL_PERIOD)
        max_step = self.recovery_rate * CONTROL_PERIOD + 1e-9
        levels, out = self.levels, []
        falling_back = (levels == 1) | (levels == 2)
        # steps leaving a fallback level (to RECOVERY, or to NORMAL at once when the gap is within one slew step)
        leaving = np.flatnonzero(falling_back[:-1] & ~falling_back[1:]) + 1
        for r in leaving:
            if self.caused[max(0, r - wait):r + 1].any():
                out.append(f"step {r}: recovery after fewer than {wait} fresh steps")
        for r in np.flatnonzero((levels[1:] == 3) | ((levels[1:] == 0) & (levels[:-1] != 0))) + 1:
            jump = np.abs(self.commands[r] - self.commands[r - 1]).max()
            if jump > max_step:
                out.append(f"step {r}: command step {jump:.3f} V > {max_step:.3f} V while recovering")
        return out

    @property
    def recovered(self) -> bool:
        """Left every fallback level and ended at NORMAL."""
        return self.levels[-1] == 0


def run_case(scenario: str, spec: str | None, *, mode: str = "fis", seed: int = 1,
             bag: Path | None = None) -> FaultRun:
    """The recorded closed loop of ``scenario`` with fault ``spec`` (None: no fault); ``bag``: keep the bag there
    (else a temporary one, deleted once counted)."""
    config = load_config(scenario=scenario, overrides={"run.mode": mode, "run.seed": seed})
    values = config.values_dict()
    _warm_up(build_closed_loop(values))
    loop = build_closed_loop(values)
    faults = (parse_fault(spec),) if spec else ()
    record = _CaseRecord(loop, faults[0].topic if faults else "")
    with tempfile.TemporaryDirectory(prefix="edtsc-fault-case-") as scratch:
        out = Path(bag) if bag is not None else Path(scratch) / "bag"
        _run_faulted(config, loop, out=out, progress=None, faults=faults, max_steps=None, observe=record.step)
        published = json.loads(custom_data(out)["edtsc.published"])
        recorded = recorded_counts(out)
        lost = json.loads(custom_data(out)["edtsc.fault_lost"])
    params = loop.integrator.fallback_params
    return FaultRun(scenario=scenario, spec=spec or "none", commands=np.array(record.commands),
                    levels=np.array(record.levels), body_slip=np.array(record.beta), path_error=np.array(record.path),
                    caused=np.array(record.caused), withheld=np.array(record.withheld), statuses=record.statuses,
                    lost=lost, unpublished=record.unpublished, recovery_time=params.recovery_time,
                    recovery_rate=params.recovery_rate, published=published, recorded=recorded,
                    rejected_commands=loop.command_check.rejected, timed_out=np.array(record.timed_out),
                    lost_commands=loop.command_timeout.lost, bag=Path(bag) if bag is not None else None)


class _CaseRecord:
    """What run_case keeps of each step (engine._run_faulted's ``observe``)."""

    _CHAIN_TOPICS = tuple(t.name for t in (topics.TRACTION, topics.LATERAL, topics.YAW, topics.SLIP))

    def __init__(self, loop, topic: str) -> None:
        self._fallback = loop.integrator.fallback
        self._topic = topic
        self.commands, self.levels, self.beta, self.path, self.caused, self.withheld = [], [], [], [], [], []
        self.timed_out: list[bool] = []
        self.statuses: list[tuple[int, str, int, str]] = []
        self.unpublished: dict[str, int] = {}

    def step(self, k: int, published, changed, lost) -> None:
        # what the plant applied: the integrator's command (a foreign one is rejected), or with the integrator
        # killed the plant's zero-torque command (edtsc_plant.command_timeout)
        command = published[APPLIED_COMMAND]
        self.commands.append((command.left, command.right))
        self.levels.append(int(self._fallback.level))
        self.caused.append(bool(self._fallback.causes))
        self.withheld.append(self._topic in lost)
        self.timed_out.append(published[topics.STEP_TIMING.name].deadline_missed)  # lockstep: only a lost command
        truth = published[topics.GROUND_TRUTH.name]
        self.beta.append(truth.body_slip_angle)
        self.path.append(truth.path_lateral_error)
        self.statuses.extend((k, node, level, message) for node, level, message, _ in changed)
        for name in self._CHAIN_TOPICS:
            if name not in published:
                self.unpublished[name] = self.unpublished.get(name, 0) + 1


def recorded_counts(bag: Path) -> dict[str, int]:
    """Messages per topic in ``bag``'s MCAP file, counted record by record with the mcap library (not from the
    bag's metadata nor its summary)."""
    from mcap.reader import make_reader

    counts: Counter = Counter()
    with open(next(Path(bag).glob("*.mcap")), "rb") as stream:
        for _schema, channel, _message in make_reader(stream).iter_messages():
            counts[channel.topic] += 1
    return dict(sorted(counts.items()))


def row(run: FaultRun, nominal: FaultRun, engine: str = "inprocess") -> dict[str, object]:
    """The README table's figures of one case against the same scenario without a fault."""
    level = expected_level(run.spec)
    reached = run.reached_ms(level) if level is not None else None
    if run.lost_commands:  # the integrator killed: the plant's zero torque is the fallback, from the fault's step
        first = round(parse_fault(run.spec).start / CONTROL_PERIOD)
        reached = (int(np.flatnonzero(run.timed_out)[0]) - first) * CONTROL_PERIOD * 1e3
    return {"engine": engine, "scenario": run.scenario, "fault": run.spec, "expected level": level,
            "reached ms": reached, "max beta deg": float(np.degrees(np.max(np.abs(run.body_slip)))),
            "max path error m": float(np.max(np.abs(run.path_error))),
            "nominal path error m": float(np.max(np.abs(nominal.path_error))),
            "non-finite commands": int(np.count_nonzero(~np.isfinite(run.commands))),
            "lost": sum(run.lost.values()), "unpublished": sum(run.unpublished.values()),
            # the publishers' own counts (edtsc.published: in process the engine's, over ROS each node's; "-"
            # without them)
            "not recorded": sum(run.not_recorded().values()) if run.published else None,
            "rejected": run.rejected_commands, "lost commands": run.lost_commands}


def _ros_rows(scenarios) -> list[dict[str, object]]:
    from edtsc_bringup.api.fault_matrix_ros import ros_fault_cases, run_ros_case

    rows = []
    with tempfile.TemporaryDirectory(prefix="edtsc-faults-ros-") as root:
        for name in scenarios:
            nominal = run_case(name, None)  # the fault-free lockstep graph equals it (tests/bringup/test_sil_run.py)
            rows += [row(run_ros_case(name, spec, Path(root) / f"{name}-{i}"), nominal, engine="ros")
                     for i, (spec, _level) in enumerate(ros_fault_cases(name))]
    return rows


def format_table(rows: list[dict[str, object]]) -> str:
    """Markdown: one line per case."""
    lines = ["| engine | scenario | fault | fallback level | reached [ms] | max abs beta [deg] | max path error [m] "
             "(no fault) | messages lost on the wire | core steps not published | published, not in the bag | "
             "non-finite commands |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        level = "none (undetectable)" if r["expected level"] is None else str(r["expected level"])
        if str(r["fault"]).startswith("foreign.command"):
            level = f"none ({r['rejected']} foreign commands rejected by the plant)"
        if r.get("lost commands"):
            level = f"plant: zero torque ({r['lost commands']} commands lost)"
        reached = "-" if r["reached ms"] is None else f"{r['reached ms']:.0f}"
        lines.append(f"| {r.get('engine', 'inprocess')} | {r['scenario']} | `{r['fault']}` | {level} | {reached} | "
                     f"{r['max beta deg']:.2f} | "
                     f"{r['max path error m']:.2f} ({r['nominal path error m']:.2f}) | {r['lost']} | "
                     f"{r['unpublished']} | {'-' if r['not recorded'] is None else r['not recorded']} | "
                     f"{r['non-finite commands']} |")
    return "\n".join(lines)


def faults_command(*, report: bool = True, scenario: list[str] | None = None, out: Path | None = None,
                   ros: bool = False) -> int:
    """``edtsc faults --report``: run the matrix and print (or write, ``out``) its table (``report``: the only
    action so far, required by the parser); ``ros``: also the ROS engine's rows (api/fault_matrix_ros.py, the same
    scenarios), their bags in a temporary directory."""
    rows = []
    scenarios = scenario or ("dlc100", "track")
    for name in scenarios:
        nominal = run_case(name, None)
        for spec, _level in fault_cases(name):
            rows.append(row(run_case(name, spec), nominal))
    if ros:
        rows += _ros_rows(scenarios)
    table = format_table(rows)
    if out is not None:
        from edtsc_bringup.api.output import write_files

        write_files({out: (table + "\n").encode()}, what=f"--out {out}")
    print(table)
    return 0

"""``edtsc tune-control --out DIR [--mode fis|independent] [--trials N] [--jobs N] [--seed S] [--space KEY=LO:HI[:log]]
[--set KEY=VALUE] [--params FILE]``: closed-loop tuning of the control gains with Optuna (issue 12, section 4).

Every trial runs the closed loop in process (the engine's cores in the engine's order, :func:`simulate`, no bag)
on the scenarios of :data:`SCENARIOS`, against mode ``off`` run once with the same parameters and seed. Judged by
the ground truth's reference yaw rate, as the report does.

Objectives (both minimised, ratios run / off, 1 = no better than off):

1. ``nominal``: the mean of the yaw-rate error RMS ratios on ``track``, ``dlc40`` and ``dlc100``;
2. ``robust``: the mean on the wet and icy lane changes (dlc100 road.mu 0.6, dlc40 road.mu 0.4) and the
   ``split_mu`` launch.

Constraints (feasible when every value is <= 0; Optuna's constrained TPE, ``Trial.set_constraint``):

- no oscillation: per scenario, the yaw-rate error minus its centred 0.33 s moving average (the content above
  ~3 Hz), RMS, at most the baseline's: ratio - 1;
- no cost: the ``track`` segment time at most mode ``off``'s (difference in s); the lane changes' path-error RMS
  at most 1.1x mode ``off``'s;
- the car kept: |beta| < 10 deg on every scenario, from 3 m/s up (:data:`BETA_MIN_SPEED`).

Workers: a ``multiprocessing`` pool of ``--jobs`` processes; the sampler asks for ``--jobs`` trials at a time
(ask-and-tell) and the pool runs them, so a seeded study is reproducible for a given ``--jobs``. Its first trial is
the configured values of the searched keys when they lie inside the search ranges: a re-tune starts from the
defaults, not from random points only.

Output (DIR, atomically: ``DIR.partial`` then a rename): ``trials.csv`` and ``trials.json`` (every trial: its
parameters, objectives, constraints and per-scenario metrics), ``pareto.json`` (the feasible Pareto set and the
chosen trial: the feasible Pareto trial of least ``nominal + robust``, or with no feasible trial the least
violating one, :func:`least_violating`) and ``pareto.png`` (objective 1 against 2).
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from edtsc_bringup.api import metrics as m
from edtsc_bringup.api.output import json_safe, write_directory
from edtsc_bringup.api.report import SLIP_MIN_SPEED, scenario_geometry
from edtsc_common import topics
from edtsc_common.config import parse_set_arguments
from edtsc_common.errors import ParameterError
from edtsc_common.run import CONTROL_PERIOD

__all__ = [
    "DEFAULT_SPACES",
    "SCENARIOS",
    "Case",
    "case_metrics",
    "oscillation_rms",
    "parse_space",
    "simulate",
    "tune_control",
    "tune_control_command",
]

SCHEMA = "edtsc.tune_control/1"
OSCILLATION_WINDOW = 0.33  # [s] centred moving average: the error minus it is the content above ~3 Hz
MAX_BODY_SLIP_DEG = 10.0  # [deg] |beta| bound of the "car kept" constraint (issue 12)
BETA_MIN_SPEED = 3.0  # [m/s] |beta| judged from here up (yaw_controller.min_speed): below it beta = atan(vy/vx)
# of a launch at walking pace reads 10-16 deg for 0.2 m/s of sideways creep (split_mu at 0.7 m/s)
PATH_ERROR_RATIO = 1.1  # lane-change path-error RMS at most 1.1x mode off's


@dataclass(frozen=True)
class Case:
    """One scenario of the objective: a label, the scenario name and its extra ``--set`` overrides."""

    label: str
    scenario: str
    overrides: tuple[str, ...]
    group: str  # "nominal" or "robust": which objective it enters
    lane_change: bool  # the path-error constraint applies


SCENARIOS: tuple[Case, ...] = (
    Case("track", "track", (), "nominal", False),
    Case("dlc40", "dlc40", (), "nominal", True),
    Case("dlc100", "dlc100", (), "nominal", True),
    Case("dlc100_mu0.6", "dlc100", ("road.mu=0.6",), "robust", True),
    Case("dlc40_mu0.4", "dlc40", ("road.mu=0.4",), "robust", True),
    Case("split_mu", "split_mu", (), "robust", False),
)

# KEY -> (low, high, log): the gains each mode's controller reads (a table per mode, alike by design)
DEFAULT_SPACES: dict[str, dict[str, tuple[float, float, bool]]] = {
    "fis": {
        # the ranges of the study behind the defaults (docs/tuning/fis_leak/), each holding its default
        "fis.gain": (0.25, 0.75, False),
        "fis.yaw_rate_error_range": (0.2, 0.6, True),
        "fis.traction_gain": (0.0, 0.05, False),
        "fis.yaw_integral_gain": (15.0, 75.0, False),
        "fis.reference_feedforward_time": (0.004, 0.03, False),
        "fis.reference_feedforward_speed_exponent": (0.0, 1.6, False),
        "fis.schedule_speed_exponent": (-0.4, 0.3, False),
        "fis.yaw_integral_leak_time": (0.0, 0.6, False),
    },
    "independent": {
        "yaw_controller.proportional_gain": (1000.0, 15000.0, True),
        "yaw_controller.integral_gain": (1000.0, 300000.0, True),
        "yaw_controller.lateral_moment_compensation": (0.0, 1.0, False),
        "slip_controller.max_voltage_correction": (20.0, 150.0, False),
        "slip_controller.proportional_gain": (5.0, 80.0, True),
        "slip_controller.integral_gain": (50.0, 2000.0, True),
    },
}


# --- one closed-loop run, in memory ----------------------------------------------------------------------
def simulate(values: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Run the closed loop to the scenario's end in process (the engine's cores and call order, engine.py,
    without recording) and return the ground-truth series: t [s], vx [m/s], yaw_rate and its reference
    [rad/s], beta [rad], rear slip ratios [-] (n, 2), path lateral error [m], distance [m]."""
    from edtsc_bringup.api.cores import build_closed_loop
    from edtsc_bringup.api.engine import closed_loop_steps

    loop = build_closed_loop(values)
    plant = loop.plant
    max_steps = round(loop.run.duration / CONTROL_PERIOD) if loop.run.duration > 0 else None
    rows = []
    truth_ = topics.GROUND_TRUTH.name
    for _, current in closed_loop_steps(loop, values, max_steps=max_steps):
        truth = current[truth_]
        rows.append((plant.time, truth.vx, truth.yaw_rate, truth.yaw_rate_reference, truth.body_slip_angle,
                     truth.slip_ratio[2], truth.slip_ratio[3], truth.path_lateral_error, truth.distance))
    a = np.asarray(rows, dtype=float).reshape(-1, 9)
    return {"t": a[:, 0], "vx": a[:, 1], "yaw_rate": a[:, 2], "yaw_rate_reference": a[:, 3], "beta": a[:, 4],
            "slip_ratio": a[:, 5:7], "path_error": a[:, 7], "distance": a[:, 8]}


def oscillation_rms(error: np.ndarray, *, dt: float = CONTROL_PERIOD, window: float = OSCILLATION_WINDOW) -> float:
    """RMS [rad/s] of the yaw-rate error minus its centred moving average over ``window`` [s] (odd samples;
    the ends average over the samples that exist): the error content above ~1/window."""
    e = np.asarray(error, dtype=float)
    n = max(1, round(window / dt)) | 1
    kernel = np.ones(n)
    average = np.convolve(e, kernel, mode="same") / np.convolve(np.ones_like(e), kernel, mode="same")
    return m.rms(e - average)


def case_metrics(series: Mapping[str, np.ndarray], *, path_length: float | None) -> dict[str, float]:
    """The figures the objective and constraints read, from one run's series (units in the names' sense)."""
    error = m.yaw_rate_error(series["yaw_rate"], series["yaw_rate_reference"])
    moving = np.abs(series["vx"]) >= SLIP_MIN_SPEED
    slip = m.rear_slip_worst(series["slip_ratio"][:, 0], series["slip_ratio"][:, 1])[moving]
    segment, _ = m.segment_time(series["t"], series["distance"], path_length=path_length)
    return {"yaw_rate_error_rms": m.rms(error), "yaw_rate_error_peak": m.peak(error),
            "oscillation_rms": oscillation_rms(error), "slip_ratio_rms": m.rms(slip), "slip_ratio_peak": m.peak(slip),
            "path_error_rms": m.rms(series["path_error"]), "segment_time": segment,
            "body_slip_peak_deg": math.degrees(m.peak(series["beta"])),
            "body_slip_peak_moving_deg": math.degrees(m.peak(series["beta"][np.abs(series["vx"]) >= BETA_MIN_SPEED]))}


# --- the study ---------------------------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(base: Mapping[str, Any], params_files: Sequence[Path], mode: str) -> None:
    _WORKER.update(base=dict(base), params_files=list(params_files), mode=mode)


def _evaluate(task: tuple[int, Mapping[str, Any], str]) -> tuple[int, dict[str, dict[str, float]]]:
    """Per case, the metrics of one parameter set (task: trial number, KEY -> value, mode)."""
    from edtsc_bringup.api.sim import run_config

    number, params, mode = task
    out = {}
    for case in SCENARIOS:
        overrides = [f"{k}={v}" for k, v in _WORKER["base"].items()] + list(case.overrides)
        overrides += [f"{k}={v!r}" for k, v in params.items()]
        config = run_config(scenario=case.scenario, mode=mode, overrides=overrides,
                            params_files=_WORKER["params_files"])
        out[case.label] = case_metrics(simulate(config.values_dict()),
                                       path_length=scenario_geometry(case.scenario).path_length)
    return number, out


def objectives(run: Mapping[str, Mapping[str, float]], off: Mapping[str, Mapping[str, float]]) -> tuple[float, float]:
    """(nominal, robust): mean yaw-rate error RMS ratios run / off over each group of :data:`SCENARIOS`."""
    def mean_ratio(group: str) -> float:
        ratios = [run[c.label]["yaw_rate_error_rms"] / off[c.label]["yaw_rate_error_rms"]
                  for c in SCENARIOS if c.group == group]
        return float(np.mean(ratios))

    return mean_ratio("nominal"), mean_ratio("robust")


def constraints(run: Mapping[str, Mapping[str, float]], off: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    """Name -> value, feasible when <= 0 (module docstring); a non-finite figure counts as violated (1e6)."""
    out: dict[str, float] = {}
    for c in SCENARIOS:
        r, b = run[c.label], off[c.label]
        out[f"{c.label}.oscillation"] = r["oscillation_rms"] / b["oscillation_rms"] - 1.0
        out[f"{c.label}.body_slip"] = r["body_slip_peak_moving_deg"] - MAX_BODY_SLIP_DEG
        if c.lane_change:
            out[f"{c.label}.path_error"] = r["path_error_rms"] / b["path_error_rms"] - PATH_ERROR_RATIO
    out["track.segment_time"] = run["track"]["segment_time"] - off["track"]["segment_time"]
    return {k: (v if math.isfinite(v) else 1e6) for k, v in out.items()}


def parse_space(items: Sequence[str], mode: str) -> dict[str, tuple[float, float, bool]]:
    """``["KEY=LO:HI", "KEY=LO:HI:log"]`` -> KEY -> (low, high, log); none given: :data:`DEFAULT_SPACES`."""
    if not items:
        return dict(DEFAULT_SPACES[mode])
    space = {}
    for item in items:
        key, sep, spec = item.partition("=")
        parts = spec.split(":")
        try:
            low, high = float(parts[0]), float(parts[1])
        except (IndexError, ValueError):
            raise ParameterError(f"--space {item}: expected KEY=LO:HI or KEY=LO:HI:log") from None
        log = len(parts) == 3 and parts[2] == "log"
        if not sep or not key or len(parts) not in (2, 3) or (len(parts) == 3 and not log) or not low < high \
                or (log and low <= 0.0):
            raise ParameterError(f"--space {item}: expected KEY=LO:HI or KEY=LO:HI:log with LO < HI (LO > 0 for log)")
        space[key.strip()] = (low, high, log)
    return space


def _validate(space: Mapping[str, tuple[float, float, bool]], base: Mapping[str, Any],
              params_files: Sequence[Path], mode: str) -> None:
    """Every key and both bounds build a valid closed loop (a bad name or range is a one-line error here)."""
    from edtsc_bringup.api.sim import run_config

    for bound in (0, 1):
        overrides = [f"{k}={v}" for k, v in base.items()] + [f"{k}={v[bound]!r}" for k, v in space.items()]
        run_config(scenario="dlc40", mode=mode, overrides=overrides, params_files=list(params_files))


def _row(number: int, params: Mapping[str, Any], run: Mapping[str, Mapping[str, float]],
         off: Mapping[str, Mapping[str, float]]) -> dict[str, Any]:
    nominal, robust = objectives(run, off)
    cons = constraints(run, off)
    reductions = {f"{label}.yaw_rms_reduction_pct": m.reduction_pct(baseline=off[label]["yaw_rate_error_rms"],
                                                                    run=run[label]["yaw_rate_error_rms"])
                  for label in run}
    return {"trial": number, "params": dict(params), "nominal": nominal, "robust": robust,
            "feasible": all(v <= 0.0 for v in cons.values()), "constraints": cons, "reductions": reductions,
            "metrics": {k: dict(v) for k, v in run.items()}}


def pareto(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The feasible rows no other feasible row dominates in (nominal, robust)."""
    feasible = [r for r in rows if r["feasible"]]
    return [r for r in feasible if not any(
        o["nominal"] <= r["nominal"] and o["robust"] <= r["robust"]
        and (o["nominal"] < r["nominal"] or o["robust"] < r["robust"]) for o in feasible)]


def least_violating(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """With no feasible trial: the trial that violates the fewest constraints, then by the smallest sum of
    violations, then by ``nominal + robust`` (the caller reports it as infeasible, ``feasible`` is False)."""
    def key(r: Mapping[str, Any]) -> tuple[int, float, float]:
        positive = [v for v in r["constraints"].values() if v > 0.0]
        return len(positive), sum(positive), r["nominal"] + r["robust"]

    return min(rows, key=key) if rows else None


def _defaults_in_space(space: Mapping[str, tuple[float, float, bool]], base: Mapping[str, Any],
                       params_files: Sequence[Path], mode: str) -> dict[str, float]:
    """The configured values of the searched keys, or {} when any lies outside its range (the sampler could
    not take it as a trial)."""
    from edtsc_bringup.api.sim import run_config

    values = run_config(scenario=SCENARIOS[0].scenario, mode=mode, overrides=[f"{k}={v}" for k, v in base.items()],
                        params_files=params_files).values_dict()
    start = {key: float(values[key]) for key in space}
    inside = all(lo <= start[key] <= hi for key, (lo, hi, _) in space.items())
    return start if inside else {}


def run_study(*, mode: str, space: Mapping[str, tuple[float, float, bool]], trials: int, jobs: int, seed: int,
              base: Mapping[str, Any], params_files: Sequence[Path], log=None) -> dict[str, Any]:
    """The study (module docstring): the baseline, then ``trials`` trials in batches of ``jobs``."""
    import optuna

    if log is None:
        def log(line: str) -> None:
            print(line, flush=True)

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=max(4, min(10, trials // 3)))
    study = optuna.create_study(directions=["minimize", "minimize"], sampler=sampler)
    ctx = multiprocessing.get_context("fork" if os.name == "posix" else "spawn")
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    with ctx.Pool(jobs, initializer=_init_worker, initargs=(dict(base), list(params_files), mode)) as pool:
        _, off = pool.apply(_evaluate, ((-1, {}, "off"),))
        default_row = _row(-1, {}, pool.apply(_evaluate, ((-1, {}, mode),))[1], off)
        violated = ", ".join(k for k, v in default_row["constraints"].items() if v > 0.0) or "none"
        log(f"defaults: nominal {default_row['nominal']:.3f} robust {default_row['robust']:.3f} "
            f"violated: {violated}")
        start = _defaults_in_space(space, base, params_files, mode)
        if start:  # the sampler's first trial is the current defaults, so a re-tune starts from what works
            study.enqueue_trial(start)
        while len(rows) < trials:
            batch = [study.ask() for _ in range(min(jobs, trials - len(rows)))]
            tasks = []
            for trial in batch:
                params = {k: trial.suggest_float(k, lo, hi, log=lg) for k, (lo, hi, lg) in space.items()}
                tasks.append((trial.number, params, mode))
            for (number, params, _), (_, run) in zip(tasks, pool.map(_evaluate, tasks), strict=True):
                row = _row(number, params, run, off)
                trial = next(t for t in batch if t.number == number)
                for key, value in row["constraints"].items():  # constrained TPE: feasible when all <= 0
                    trial.set_constraint(key, value)
                study.tell(trial, [row["nominal"], row["robust"]])
                rows.append(row)
                violated = ", ".join(k for k, v in row["constraints"].items() if v > 0.0) or "none"
                log(f"trial {number:3d}: nominal {row['nominal']:.3f} robust {row['robust']:.3f} "
                    f"violated: {violated}")
    front = pareto(rows)
    chosen = min(front, key=lambda r: r["nominal"] + r["robust"]) if front else least_violating(rows)
    return {"schema": SCHEMA, "mode": mode, "seed": seed, "jobs": jobs, "trials": trials,
            "space": {k: list(v) for k, v in space.items()}, "base_overrides": dict(base),
            "params_files": [str(p) for p in params_files], "scenarios": [c.__dict__ for c in SCENARIOS],
            "objectives": ["nominal", "robust"], "baseline_off": off, "defaults": default_row, "rows": rows,
            "pareto": [r["trial"] for r in front], "chosen": chosen, "wall_time_s": time.perf_counter() - started}


# --- output ------------------------------------------------------------------------------------------------
def csv_text(result: Mapping[str, Any]) -> str:
    keys = list(result["space"])
    rows = result["rows"]
    cons = list(rows[0]["constraints"]) if rows else []
    reds = list(rows[0]["reductions"]) if rows else []
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["trial", "nominal", "robust", "feasible", "pareto", *keys, *reds, *cons])
    front = set(result["pareto"])
    for r in rows:
        writer.writerow([r["trial"], f"{r['nominal']:.6g}", f"{r['robust']:.6g}", r["feasible"], r["trial"] in front,
                         *(f"{r['params'][k]:.6g}" for k in keys), *(f"{r['reductions'][k]:.4g}" for k in reds),
                         *(f"{r['constraints'][k]:.4g}" for k in cons)])
    return buffer.getvalue()


def pareto_png(result: Mapping[str, Any]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    rows = result["rows"]
    front = set(result["pareto"])
    for feasible, style in ((False, dict(c="0.75", marker="x", label="infeasible")),
                            (True, dict(c="tab:blue", marker="o", label="feasible"))):
        pts = [(r["nominal"], r["robust"]) for r in rows if r["feasible"] is feasible and r["trial"] not in front]
        if pts:
            ax.scatter(*zip(*pts, strict=True), s=18, **style)
    pts = sorted((r["nominal"], r["robust"]) for r in rows if r["trial"] in front)
    if pts:
        ax.plot(*zip(*pts, strict=True), "o-", c="tab:red", label="Pareto set (feasible)")
    d = result["defaults"]
    ax.scatter([d["nominal"]], [d["robust"]], marker="*", s=120, c="k", label="defaults")
    ax.set_xlabel("nominal: mean yaw-rate error RMS / off (track, dlc40, dlc100)")
    ax.set_ylabel("robust: mean ratio (wet, icy DLC, split-mu)")
    ax.set_title(f"edtsc tune-control, mode {result['mode']}, {len(rows)} trials")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()


def tune_control(*, out: Path, mode: str = "fis", trials: int = 24, jobs: int | None = None, seed: int = 1,
                 space_items: Sequence[str] = (), overrides: Sequence[str] = (),
                 params_files: Sequence[Path] = ()) -> dict[str, Any]:
    """Validate, run the study and write DIR (module docstring); returns the result dict."""
    if mode not in DEFAULT_SPACES:
        raise ParameterError(f"--mode: must be one of {', '.join(DEFAULT_SPACES)}, got {mode!r}")
    if trials < 1:
        raise ParameterError(f"--trials: must be >= 1, got {trials}")
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ParameterError(f"--jobs: must be >= 1, got {jobs}")
    if out.exists():
        raise ParameterError(f"--out {out}: already exists")
    base = parse_set_arguments(overrides)
    space = parse_space(space_items, mode)
    _validate(space, base, params_files, mode)
    result = run_study(mode=mode, space=space, trials=trials, jobs=jobs, seed=seed, base=base,
                       params_files=params_files)
    safe = json_safe(result)
    write_directory(out, {
        "trials.csv": csv_text(result).encode(),
        "trials.json": (json.dumps(safe, indent=1, allow_nan=False) + "\n").encode(),
        "pareto.json": (json.dumps({"pareto": [r for r in safe["rows"] if r["trial"] in set(result["pareto"])],
                                    "chosen": safe["chosen"], "defaults": safe["defaults"]},
                                   indent=1, allow_nan=False) + "\n").encode(),
        "pareto.png": pareto_png(result),
    }, what=f"--out {out}")
    return result


def tune_control_command(*, out: Path, mode: str = "fis", trials: int = 24, jobs: int | None = None, seed: int = 1,
                         space: Sequence[str] = (), params_files: Sequence[Path] = (),
                         overrides: Sequence[str] = ()) -> int:
    """The ``edtsc tune-control`` shell (see cli.py); ``space`` is the repeatable ``--space``."""
    result = tune_control(out=out, mode=mode, trials=trials, jobs=jobs, seed=seed,
                          space_items=space, overrides=overrides, params_files=params_files)
    chosen = result["chosen"]
    if chosen is None:
        print("no trial ran")
        return 1
    violated = ", ".join(f"{k} {v:+.3g}" for k, v in chosen["constraints"].items() if v > 0.0)
    print(f"chosen trial {chosen['trial']}: nominal {chosen['nominal']:.3f} robust {chosen['robust']:.3f}"
          + ("" if chosen["feasible"] else f" (no feasible trial; least violating: {violated})"))
    for key, value in chosen["params"].items():
        print(f"  --set {key}={value:.6g}")
    for key, value in chosen["reductions"].items():
        print(f"  {key}: {value:.1f} %")
    return 0

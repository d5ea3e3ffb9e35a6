"""A closed-loop in-process run that keeps only what the report's metrics need: no CDR packing, no bag.

For sweeps over many runs that only need the Table IV metrics (``edtsc sweep --no-bag``). The step loop is the
in-process engine's (:func:`edtsc_bringup.api.engine.run_inprocess`): the same cores, called in the same order with
the same values, after the same warm-up; what would be serialised into the bag is collected as arrays instead and
turned into the :class:`~edtsc_bringup.api.report.RunSeries` the report builds from a bag. Every recorded field is
float64 in the bag (edtsc_msgs), so the metrics are the same numbers both ways (tested).
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from edtsc_bringup.api.cores import build_closed_loop
from edtsc_bringup.api.engine import _warm_up, closed_loop_steps
from edtsc_bringup.api.report import RunSeries
from edtsc_common import topics
from edtsc_common.config import Config
from edtsc_common.run import CONTROL_PERIOD, STEP_NS

__all__ = ["MemoryRun", "run_in_memory"]

# per step: x, y, distance, vx, gamma, gamma_ref, beta, C_f, C_r, lambda_RL, lambda_RR, F_RL, F_RR (ground truth);
# lambda_l, lambda_r, F_l, F_r (traction); beta^, C_f^, C_r^, rls_updated (lateral); gamma_des (yaw);
# V_corr,l, V_corr,r (FIS); V_l, V_r (command); throttle (driver)
_COLUMNS = 27


@dataclass(frozen=True)
class MemoryRun:
    """What :func:`run_in_memory` returns: the run as the report's series, the cores' fallback counters, timing."""

    series: RunSeries
    plant_rejected_commands: int  # commands the plant refused (non-finite: it held the last good one)
    integrator_rejected_inputs: int  # steps the integrator ran on its non-finite-input fallback
    steps: int
    wall_time: float  # [s] the step loop alone, as RunResult.wall_time


def run_in_memory(config: Config, *, label: str = "in-memory",
                  progress: Callable[[float, float], None] | None = None) -> MemoryRun:
    """Run ``config`` to the scenario's end (or run.duration) in process and return its :class:`MemoryRun`;
    ``progress(sim_time, wall)`` every 200 steps from step 0, as :func:`~edtsc_bringup.api.engine.run_inprocess`."""
    values = config.values_dict()
    _warm_up(build_closed_loop(values))
    loop = build_closed_loop(values)
    plant = loop.plant
    max_steps = round(loop.run.duration / CONTROL_PERIOD) if loop.run.duration > 0 else None
    rows: list[tuple[float, ...]] = []
    append = rows.append
    gc.collect()
    gc.freeze()
    driver_, truth_ = topics.DRIVER.name, topics.GROUND_TRUTH.name
    traction_, lateral_, yaw_ = topics.TRACTION.name, topics.LATERAL.name, topics.YAW.name
    voltage_, fis_ = topics.VOLTAGE.name, topics.FIS.name
    started = time.perf_counter()
    try:
        for k, current in closed_loop_steps(loop, values, max_steps=max_steps):
            truth, traction, lateral = current[truth_], current[traction_], current[lateral_]
            fis, command = current[fis_], current[voltage_]
            append((truth.x, truth.y, truth.distance, truth.vx, truth.yaw_rate, truth.yaw_rate_reference,
                    truth.body_slip_angle, truth.cornering_stiffness_front, truth.cornering_stiffness_rear,
                    truth.slip_ratio[2], truth.slip_ratio[3], truth.drive_force[0], truth.drive_force[1],
                    traction.slip_ratio_left, traction.slip_ratio_right, traction.drive_force_left,
                    traction.drive_force_right, lateral.body_slip_angle, lateral.cornering_stiffness_front,
                    lateral.cornering_stiffness_rear, float(bool(lateral.rls_updated)),
                    current[yaw_].yaw_rate_reference, fis.correction_left, fis.correction_right, command.left,
                    command.right, current[driver_].throttle))
            if progress is not None and k % 200 == 0:
                progress(plant.time, time.perf_counter() - started)
    finally:
        gc.unfreeze()
    wall = time.perf_counter() - started
    steps = plant.step_index
    series = _series(np.asarray(rows, dtype=float).reshape(-1, _COLUMNS), config, label)
    return MemoryRun(series=series, plant_rejected_commands=int(loop.plant.rejected_commands),
                     integrator_rejected_inputs=int(getattr(loop.integrator, "rejected_inputs", 0)), steps=steps,
                     wall_time=wall)


def _series(a: np.ndarray, config: Config, label: str) -> RunSeries:
    n = a.shape[0]
    return RunSeries(
        bag=Path(label), scenario=str(config["scenario.name"].value), mode=str(config["run.mode"].value),
        complete=True, t=(np.arange(n, dtype=np.int64) * STEP_NS).astype(float) / 1_000_000_000,  # as from stamps
        x=a[:, 0], y=a[:, 1], distance=a[:, 2], vx=a[:, 3], yaw_rate=a[:, 4], yaw_rate_reference=a[:, 5],
        body_slip=a[:, 6], cornering_stiffness_front=a[:, 7], cornering_stiffness_rear=a[:, 8],
        slip_ratio=a[:, 9:11], drive_force=a[:, 11:13], est_slip_ratio=a[:, 13:15], est_drive_force=a[:, 15:17],
        est_body_slip=a[:, 17], est_cornering_stiffness_front=a[:, 18], est_cornering_stiffness_rear=a[:, 19],
        rls_updated=a[:, 20] != 0.0, controller_yaw_rate_reference=a[:, 21], v_corr=a[:, 22:24],
        voltage=a[:, 24:26], throttle=a[:, 26], missing_steps={},
    )

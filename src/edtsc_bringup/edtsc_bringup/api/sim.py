"""``edtsc sim``: one closed-loop run, through the ROS graph or in process, recorded to a bag."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from edtsc_common.config import Config, load_config, parse_set_arguments
from edtsc_common.errors import FaultSpecError, ParameterError
from edtsc_common.faults import parse_fault


def run_config(*, scenario: str | None = None, mode: str | None = None, clock: str | None = None,
               seed: int | None = None, duration: float | None = None, params_files: list[Path] = (),
               overrides: list[str] = ()) -> Config:
    """config/ defaults, then the scenario, then ``--params`` files, then ``--set``; options act as ``--set``."""
    values: dict[str, Any] = parse_set_arguments(overrides)
    for key, value in (("run.mode", mode), ("run.clock", clock), ("run.seed", seed), ("run.duration", duration)):
        if value is not None:
            values[key] = value
    config = load_config(scenario=scenario, params_files=params_files, overrides=values)
    from edtsc_bringup.api.cores import build_closed_loop

    build_closed_loop(config.values_dict())  # validate every parameter before any process starts
    return config


def progress_printer(label: str):
    def show(sim_time: float, wall: float) -> None:
        if sim_time <= 0.0:  # the graph reports its progress once per simulated second
            print(f"\r{label}: running, first progress after 1 s of sim time", end="", file=sys.stderr, flush=True)
            return
        factor = sim_time / wall if wall > 0 else 0.0
        print(f"\r{label}: sim {sim_time:6.2f} s  real-time factor {factor:5.1f}x" + " " * 20, end="",
              file=sys.stderr, flush=True)

    return show


def execute(config: Config, *, engine: str, out: Path, label: str | None = None, quiet: bool = False,
            compose: str = "none", faults: tuple = (), realtime_priority: int = 0):
    """One run; ``compose``: ``none`` (seven processes) or ``stack`` (the five core nodes in one, ROS engine);
    ``faults``: parsed ``--fault`` specs (edtsc_common.faults); ``realtime_priority``: run_graph's."""
    if out.exists():
        raise ParameterError(f"--out {out}: already exists")
    check_faults(faults, engine, compose=compose,
                 interface=config["command.interface"].value)
    show = None if quiet else progress_printer(label or config["scenario.name"].value)
    if engine == "inprocess":
        from edtsc_bringup.api.engine import run_inprocess

        result = run_inprocess(config, out=out, progress=show, faults=faults)
    else:
        if config["plant.ideal_yaw_moment"].value:
            raise ParameterError("plant.ideal_yaw_moment: in-process engine only (--engine inprocess); the ROS "
                                 "graph's plant does not subscribe to /control/yaw")
        from edtsc_bringup.api.graph import run_graph

        result = run_graph(config, out=out, progress=show, compose=compose, faults=faults,
                           realtime_priority=realtime_priority)
    if not quiet:
        print(file=sys.stderr)
    return result


def sim_command(*, out: Path, scenario: str | None = None, mode: str | None = None, clock: str | None = None,
                engine: str = "ros", compose: str = "none", seed: int | None = None, duration: float | None = None,
                params_files: Sequence[Path] = (), overrides: Sequence[str] = (), faults: Sequence[str] = (),
                realtime_priority: int = 0) -> int:
    """The ``edtsc sim`` shell (see cli.py): one closed-loop run to the bag ``out``; exit 0 if it completed.
    ``faults``: ``--fault`` specs (edtsc_common.faults), parsed before anything runs."""
    parsed = tuple(parse_fault(spec) for spec in faults)
    config = run_config(scenario=scenario, mode=mode, clock=clock, seed=seed, duration=duration,
                        params_files=params_files, overrides=overrides)
    if compose != "none" and engine != "ros":
        raise ParameterError(f"--compose {compose}: needs --engine ros (the in-process engine has no processes)")
    check_realtime_priority(realtime_priority, engine=engine, clock=config["run.clock"].value)
    result = execute(config, engine=engine, out=out, compose=compose, faults=parsed,
                     realtime_priority=realtime_priority)
    print(f"bag: {result.bag}  steps: {result.steps}  sim time: {result.sim_time:.2f} s  "
          f"real-time factor: {result.realtime_factor:.1f}x  complete: {str(result.complete).lower()}")
    return 0 if result.complete else 1


def check_realtime_priority(priority: int, *, engine: str, clock: str) -> None:
    """``--rt-priority``: 0 (off), or 1..sched_get_priority_max(SCHED_FIFO) on a realtime ROS run; else exit 2."""
    if priority == 0:
        return
    top = os.sched_get_priority_max(os.SCHED_FIFO) if hasattr(os, "SCHED_FIFO") else 0
    if not 1 <= priority <= top:
        raise ParameterError(f"--rt-priority {priority}: must be 0 (off) or 1..{top} (SCHED_FIFO)")
    if engine != "ros" or clock != "realtime":
        raise ParameterError(f"--rt-priority {priority}: needs --engine ros --clock realtime (lockstep and the "
                             "in-process engine do not depend on scheduling)")


# wire faults both engines apply (the ROS engine through its fault relay, edtsc_bringup.fault_relay_node); both a
# foreign command publisher (api/faulted.py; the ROS engine: the foreign_publisher process) and node.kill (the ROS
# graph: SIGKILL of the process; in process: the core publishes nothing from T on, which is what the graph's relay
# makes of the kill)
_WIRE_FAULTS = ("imu.dropout", "imu.nan", "imu.bias", "wheels.stuck", "wheels.loss", "feedback.delay",
                "driver.burst_loss")
_INPROCESS_FAULTS = (*_WIRE_FAULTS, "node.kill", "foreign.command")
_ROS_FAULTS = (*_WIRE_FAULTS, "node.kill", "foreign.command")


def check_faults(faults, engine: str, *, compose: str = "none",
                 interface: str = "voltage") -> None:
    """One-line error (exit 2) for a fault the chosen engine cannot inject."""
    kills = [fault for fault in faults if fault.kind == "node.kill"]
    for fault in faults:
        if engine == "inprocess" and fault.kind not in _INPROCESS_FAULTS:
            raise FaultSpecError(f"--fault {fault.text}: {fault.kind} is not implemented yet")
        if engine != "inprocess" and fault.kind not in _ROS_FAULTS:
            raise FaultSpecError(f"--fault {fault.text}: {fault.kind} is not implemented yet")
        if engine != "inprocess" and compose != "none":
            raise FaultSpecError(f"--fault {fault.text}: the fault relay runs with the seven-process graph only "
                                 "(--compose none)")
        if engine != "inprocess" and fault.kind == "node.kill" and fault.node == "integrator" and \
                interface != "voltage":
            # the relay takes over the integrator's voltage-interface outputs only (fault_wire.relay_plan): the
            # current set-points would stop whenever the SIGKILL lands, not deterministically at T
            raise FaultSpecError(f"--fault {fault.text}: killing the integrator in the ROS engine needs "
                                 "command.interface voltage")
    if len(kills) > 1:
        raise FaultSpecError(f"--fault {kills[1].text}: one node.kill per run")
    foreign = [fault for fault in faults if fault.kind == "foreign.command"]
    if engine != "inprocess" and len(foreign) > 1:
        raise FaultSpecError(f"--fault {foreign[1].text}: one foreign.command per ROS run (one foreign publisher)")
    if engine != "inprocess" and foreign and interface != "voltage":
        raise FaultSpecError(f"--fault {foreign[0].text}: the foreign publisher sends volts on "
                             "/motors/voltage_command; needs command.interface voltage")

"""The in-process engine: the node graph's cores wired in one process, no DDS, writing the same bag.

One control step k calls the cores in the graph's data-flow order (docs/ARCHITECTURE.md) with the same domain
values the nodes would receive, so its bag equals a lockstep ROS run's message for message. The one difference,
by construction: /sim/step_timing's ``command_age`` is wall-clock time between the plant publishing step k and
the command arriving, which is 0 here; and /diagnostics carries one status per core at the end instead of the
nodes' once-a-second statuses.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from edtsc_bringup.api.cores import build_closed_loop
from edtsc_bringup.api.result import RunResult, run_custom_data
from edtsc_bringup.bagio import BagRecorder, typestore
from edtsc_common import topics
from edtsc_common.cdr import CLOCK_STRUCT, ENCAPSULATION, FastSerializer
from edtsc_common.config import Config
from edtsc_common.run import CONTROL_PERIOD, step_stamp_ns
from edtsc_common.signals import StepTiming


def run_inprocess(config: Config, *, out: Path, progress: Callable[[float, float], None] | None = None) -> RunResult:
    """Run the closed loop to the scenario's end (or run.duration) and record every contract topic to ``out``."""
    values = config.values_dict()
    loop = build_closed_loop(values)
    plant = loop.plant
    max_steps = round(loop.run.duration / CONTROL_PERIOD) if loop.run.duration > 0 else None
    # (topic, frame) serialisers, in the order a step records them (docs/ARCHITECTURE.md data flow)
    pack = {t.name: FastSerializer(t, frame_id="map" if t is topics.GROUND_TRUTH else "base_link").serialize
            for t in topics.CONTRACT if t.signal is not None}
    clock = CLOCK_STRUCT.pack
    bag = BagRecorder(out, custom=run_custom_data(config, "inprocess"))
    write_step = bag.write_step
    clock_name, timing_name = topics.CLOCK.name, topics.STEP_TIMING.name
    packers = tuple((name, pack[name]) for name in (
        topics.IMU.name, topics.WHEELS.name, topics.MOTOR_FEEDBACK.name, topics.DRIVER.name, topics.GROUND_TRUTH.name,
        topics.TRACTION.name, topics.LATERAL.name, topics.YAW.name, topics.SLIP.name, topics.VOLTAGE.name,
        topics.FIS.name))
    pack_timing = pack[timing_name]
    started = time.perf_counter()
    try:
        while not plant.finished and (max_steps is None or plant.step_index < max_steps):
            k = plant.step_index
            stamp = step_stamp_ns(k)
            imu, wheels, feedback = plant.sensors()
            driver = plant.driver_input()
            truth = plant.ground_truth()
            traction = loop.torque_observer.step(feedback, wheels, imu)
            lateral = loop.lateral_estimator.step(imu, driver, wheels, feedback)
            yaw = loop.yaw_controller.step(imu, driver, wheels, lateral)
            slip = loop.slip_controller.step(traction, driver)
            command, fis = loop.integrator.step(driver, yaw, slip, traction)
            sec, nsec = divmod(stamp, 1_000_000_000)
            timing = StepTiming(step=k, command_age=0.0, deadline_missed=False, command_step=k)
            values = (imu, wheels, feedback, driver, truth, traction, lateral, yaw, slip, command, fis)
            write_step(stamp, (
                (clock_name, ENCAPSULATION + clock(sec, nsec)),
                *[(name, serialize(stamp, value)) for (name, serialize), value in zip(packers, values, strict=True)],
                (timing_name, pack_timing(stamp, timing)),
            ))
            plant.step(command)
            if progress is not None and k % 200 == 0:
                progress(plant.time, time.perf_counter() - started)
        steps = plant.step_index
        bag.write(topics.DIAGNOSTICS.name, _final_diagnostics(loop, steps), step_stamp_ns(steps))
    except BaseException:
        bag.close(steps=None, extra={"edtsc.aborted": "true"})
        raise
    wall = time.perf_counter() - started
    complete = bag.close(steps=steps)
    return RunResult(bag=out, steps=steps, sim_time=steps * CONTROL_PERIOD, wall_time=wall, complete=complete)


def _final_diagnostics(loop, steps: int) -> bytes:
    """One status per stateful core at the end of the run, CDR-serialised with rosbags' typestore (the engine
    needs no ROS runtime; rclpy's serializer would also leave its alignment padding uninitialised)."""
    store = typestore()
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](*divmod(step_stamp_ns(steps), 1_000_000_000))
    statuses = []
    for name, extra in (("plant", {"rejected_commands": str(loop.plant.rejected_commands)}),
                        ("integrator", {"rejected_inputs": str(getattr(loop.integrator, "rejected_inputs", 0))})):
        values = [types["diagnostic_msgs/msg/KeyValue"](key=k, value=v)
                  for k, v in {"steps": str(steps), **extra}.items()]
        statuses.append(types["diagnostic_msgs/msg/DiagnosticStatus"](
            level=0, name=name, message="ok", hardware_id="edtsc-sil", values=values))
    array = types["diagnostic_msgs/msg/DiagnosticArray"](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""), status=statuses)
    return bytes(store.serialize_cdr(array, topics.DIAGNOSTICS.msgtype))

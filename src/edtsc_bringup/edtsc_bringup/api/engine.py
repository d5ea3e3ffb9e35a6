"""The in-process engine: the node graph's cores wired in one process, no DDS, writing the same bag.

One control step k calls the cores in the graph's data-flow order (docs/ARCHITECTURE.md) with the same domain
values the nodes would receive, so its bag equals a lockstep ROS run's message for message. The one difference,
by construction: /sim/step_timing's ``command_age`` is wall-clock time between the plant publishing step k and
the command arriving, which is 0 here; and /diagnostics carries one status per core at the end instead of the
nodes' once-a-second statuses. With ``plant.ideal_yaw_moment`` (design study, in process only) the plant also
takes the yaw controller's N_z each step and applies it straight to the body (:class:`IdealMomentFeedback`).
"""

from __future__ import annotations

import dataclasses
import gc
import json
import time
from collections.abc import Callable, Iterator, Sequence
from operator import itemgetter
from pathlib import Path
from typing import Any

from edtsc_bringup.api.cores import ClosedLoop, build_closed_loop
from edtsc_bringup.api.result import RunResult, run_custom_data
from edtsc_bringup.bagio import BagRecorder, typestore
from edtsc_common import topics
from edtsc_common.cdr import CLOCK_STRUCT, ENCAPSULATION, FastSerializer
from edtsc_common.config import Config
from edtsc_common.faults import FaultSpec, FaultStage
from edtsc_common.node_specs import by_name, core_nodes, step_order
from edtsc_common.run import CONTROL_PERIOD, step_stamp_ns
from edtsc_common.signals import MotorFeedback, MotorVoltage, StepTiming

PLANT = by_name("plant")
# the plant's inputs of the chain, as PlantSimulator hands them out each step
PLANT_CHAIN_OUTPUTS = (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER)
# the cores in data-flow order (node_specs.step_order: every same-step input computed before it is used)
CHAIN = step_order(core_nodes(), PLANT_CHAIN_OUTPUTS)
# what one step records, in the order a lockstep ROS step publishes it: the plant's outputs, the chain's, and the
# plant's report on the applied command (/sim/step_timing, published once the command is applied)
RECORD_ORDER = (*(t for t in PLANT.outputs if t is not topics.STEP_TIMING),
                *(t for spec in CHAIN for t in spec.outputs), topics.STEP_TIMING)


def record_order(values) -> tuple[topics.Topic, ...]:
    """RECORD_ORDER with parameter ``values``: the integrator's current set-points after its other outputs with
    ``command.interface: current`` (node_specs ``current_outputs``); RECORD_ORDER itself otherwise."""
    if topics.command_interface(values) == "voltage":
        return RECORD_ORDER
    return (*(t for t in PLANT.outputs if t is not topics.STEP_TIMING),
            *(t for spec in CHAIN for t in spec.outputs_for(values)), topics.STEP_TIMING)
# with the ideal actuator, the lateral estimator's motor feedback carries the applied moment (IdealMomentFeedback)
_SEEN_FEEDBACK = "ideal actuator: feedback as the lateral estimator sees it"


def _chain(loop: ClosedLoop, values, *, ideal: bool = False,
           ) -> tuple[tuple[Callable, tuple[str, ...], tuple[str, ...], tuple[str, ...]], ...]:
    """Per core in CHAIN order: (its step, same-step input topics, previous-step input topics, output topics).
    A previous-step input disabled by its parameter is None on every step, as the node hands its core. ``ideal``:
    the lateral estimator takes the ideal actuator's feedback (:data:`_SEEN_FEEDBACK`)."""
    def source(spec, topic) -> str:
        seen = ideal and spec.name == "lateral_estimator" and topic is topics.MOTOR_FEEDBACK
        return _SEEN_FEEDBACK if seen else topic.name

    return tuple(
        (loop.core(spec.name).step, tuple(source(spec, t) for _, t in spec.inputs),
         tuple(p.topic.name if p.enabled(values) else "" for p in spec.previous_step_inputs),
         tuple(t.name for t in spec.outputs_for(values)))
        for spec in CHAIN)


def closed_loop_steps(loop: ClosedLoop, values, *, max_steps: int | None = None,
                      ) -> Iterator[tuple[int, dict[str, Any]]]:
    """The closed loop, one control step at a time, in the graph's data-flow order (CHAIN).

    Yields ``(k, current)`` per step k, ``current`` mapping each contract topic's name to the step's value (the
    plant's sensors, driver input and ground truth, every core's outputs), before the plant applies the step's
    command; the plant steps when the caller asks for the next one. The one place the cores are wired in process:
    the engine records ``current``, the in-memory runs (api/nobag.py, api/tune_control.py) read it.
    """
    plant = loop.plant
    check = loop.command_check
    ideal = plant.ideal_yaw_moment  # the design study's ideal actuator: N_z straight to the body (simulator.py)
    ideal_feedback = IdealMomentFeedback(plant.params) if ideal else None
    # per core: its same-step inputs fetched from ``current`` by one C-level getter (a tuple, in input order)
    chain = tuple((step, _fetcher(inputs), previous_inputs, outputs)
                  for step, inputs, previous_inputs, outputs in _chain(loop, values, ideal=ideal))
    imu_, wheels_, feedback_, driver_ = (t.name for t in PLANT_CHAIN_OUTPUTS)
    # the plant takes the volts, or with command.interface current the current set-points (its inverter's loop)
    truth_, voltage_, yaw_ = topics.GROUND_TRUTH.name, topics.command_topic(values).name, topics.YAW.name
    previous: dict[str, Any] = {}  # topic -> value of the previous step: the previous-step inputs' source
    while not plant.finished and (max_steps is None or plant.step_index < max_steps):
        k = plant.step_index
        imu, wheels, feedback = plant.sensors()
        current = {imu_: imu, wheels_: wheels, feedback_: feedback, driver_: plant.driver_input()}
        if ideal:
            current[_SEEN_FEEDBACK] = ideal_feedback.seen(feedback)
        for step, fetch, previous_inputs, outputs in chain:
            # a core without previous-step inputs (four of five) takes its same-step inputs' tuple as it is
            result = (step(*fetch(current), *[previous.get(name) for name in previous_inputs]) if previous_inputs
                      else step(*fetch(current)))
            if len(outputs) == 1:
                current[outputs[0]] = result
            else:
                current.update(zip(outputs, result, strict=True))
        current[truth_] = plant.ground_truth()
        yield k, current
        command = current[voltage_]
        if not check.accept(command):  # the plant applies only its run's commands (plant_node's rule)
            raise RuntimeError(unaccepted_command(check, command))
        if ideal:
            moment = current[yaw_].yaw_moment
            plant.step(command, moment)
            ideal_feedback.applied = moment
        else:
            plant.step(command)
        previous = current


def _fetcher(names: tuple[str, ...]) -> Callable[[dict[str, Any]], tuple]:
    """``fetch(current)``: the tuple of ``current[name]`` for ``names`` (itemgetter returns a bare value for one
    name, and raises on none: wrapped for those)."""
    if len(names) >= 2:
        return itemgetter(*names)
    return lambda current: tuple(current[name] for name in names)


def unaccepted_command(check, command) -> str:
    """The error of an in-process run whose own integrator's command the plant refuses (lockstep would wait for
    ever): the two ends were built with different tokens."""
    return (f"run.command_token: the plant expects token {check.token}, the integrator stamped {command.run_token} "
            "(built from different parameters)")


def run_inprocess(config: Config, *, out: Path, progress: Callable[[float, float], None] | None = None,
                  faults: Sequence[FaultSpec] = ()) -> RunResult:
    """Run the closed loop to the scenario's end (or run.duration) and record every contract topic to ``out``;
    with ``faults``, injected on the wire (:mod:`edtsc_bringup.api.faulted`)."""
    values = config.values_dict()
    _warm_up(build_closed_loop(values))
    loop = build_closed_loop(values)
    plant = loop.plant
    max_steps = round(loop.run.duration / CONTROL_PERIOD) if loop.run.duration > 0 else None
    if faults:
        return _run_faulted(config, loop, out=out, progress=progress, faults=faults, max_steps=max_steps)
    order = record_order(values)
    bag = BagRecorder(out, topics=topics.contract(values), custom=run_custom_data(config, "inprocess"))
    write_step = bag.step_writer([t.name for t in order])
    clock = CLOCK_STRUCT.pack
    # one serialiser per topic after /clock (ground truth in the world frame)
    packers = tuple((t.name, FastSerializer(t, frame_id="map" if t is topics.GROUND_TRUTH else "base_link").serialize)
                    for t in order[1:])
    timing_ = topics.STEP_TIMING.name
    # Everything built so far (modules, cores, numba dispatchers) lives for the whole run: moved out of the
    # collector's sight, a full collection no longer walks it (docs/measurements.md)
    gc.collect()
    gc.freeze()
    started = time.perf_counter()
    try:
        for k, current in closed_loop_steps(loop, values, max_steps=max_steps):
            stamp = step_stamp_ns(k)
            current[timing_] = StepTiming(step=k, command_age=0.0, deadline_missed=False, command_step=k)
            write_step(stamp, (ENCAPSULATION + clock(*divmod(stamp, 1_000_000_000)),
                               *[pack(stamp, current[name]) for name, pack in packers]))
            if progress is not None and k % 200 == 0:
                progress(plant.time, time.perf_counter() - started)
        steps = plant.step_index
        bag.write(topics.DIAGNOSTICS.name, _final_diagnostics(loop, steps), step_stamp_ns(steps))
    except BaseException:
        bag.close(steps=None, extra={"edtsc.aborted": "true"})
        raise
    finally:
        gc.unfreeze()
    wall = time.perf_counter() - started
    complete = bag.close(steps=steps)
    return RunResult(bag=out, steps=steps, sim_time=steps * CONTROL_PERIOD, wall_time=wall, complete=complete)


class IdealMomentFeedback:
    """What the lateral estimator measures of the ideal actuator (``plant.ideal_yaw_moment``).

    The estimator reads the yaw moment of the motors from their currents, N_z = (t/2) K_t (I_r - I_l) / (G r)
    (edtsc_estimators.lateral). The ideal actuator has no current; it reports the moment it applied over the last
    interval as the equivalent current difference, split +-dI/2 on the motors' measured currents (their sum, the
    drive, unchanged), so the body-slip observer and the RLS (eqs 26-41) see the moment that acted on the body. The
    recorded /motors/feedback and the torque observer keep the true measured currents.
    """

    def __init__(self, params) -> None:
        vehicle, motor = params.vehicle, params.motor
        self._amps_per_moment = 2.0 * motor.gear_ratio * vehicle.wheel_radius / (vehicle.track_width
                                                                                 * motor.torque_constant)
        self.applied = 0.0  # [N m] N_z applied over [t_k-1, t_k)

    def seen(self, feedback: MotorFeedback) -> MotorFeedback:
        """``feedback`` with the applied moment's equivalent current difference [A] added."""
        half = 0.5 * self._amps_per_moment * self.applied
        return dataclasses.replace(feedback, current_left=feedback.current_left - half,
                                   current_right=feedback.current_right + half)


def _warm_up(loop: ClosedLoop) -> None:
    """One step of every core (its node_specs ``warm_up`` arguments) and of the plant on a throw-away loop, as each
    node does at start-up (signals.WARM_UP_IMU): numba's cache loads and first-call dispatch happen before the
    clock starts, in both engines alike."""
    loop.plant.sensors()
    loop.plant.driver_input()
    loop.plant.ground_truth()
    loop.plant.step(MotorVoltage(0.0, 0.0), 0.0 if loop.plant.ideal_yaw_moment else None)
    for spec in CHAIN:
        loop.core(spec.name).step(*spec.warm_up)


def _final_diagnostics(loop, steps: int) -> bytes:
    """One status per stateful core at the end of the run, CDR-serialised with rosbags' typestore (the engine
    needs no ROS runtime; rclpy's serializer would also leave its alignment padding uninitialised)."""
    statuses = [(name, 0, "ok", {"steps": str(steps), **extra}) for name, extra in (
        ("plant", {"rejected_commands": str(loop.plant.rejected_commands),
                   "foreign_commands": str(loop.command_check.rejected)}),
        ("integrator", {"rejected_inputs": str(getattr(loop.integrator, "rejected_inputs", 0))}))]
    from edtsc_bringup.api.faulted import INTEGRITY_STATUS, TIMEOUT_STATUS  # imports this module

    if loop.command_check.rejected:  # as plant_node at its end: the foreign commands' final count
        statuses.append((INTEGRITY_STATUS, *loop.command_check.status()))
    if loop.command_timeout.lost:  # and the lost commands' (nothing without: fault-free bags unchanged)
        statuses[0][3]["lost_commands"] = str(loop.command_timeout.lost)
        statuses.append((TIMEOUT_STATUS, *loop.command_timeout.status()))
    return diagnostics_cdr(step_stamp_ns(steps), statuses)


def diagnostics_cdr(stamp_ns: int, statuses) -> bytes:
    """A DiagnosticArray of ``statuses`` ((name, level 0..3, message, key values) each) at ``stamp_ns``, CDR."""
    store = typestore()
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](*divmod(stamp_ns, 1_000_000_000))
    status_type = types["diagnostic_msgs/msg/DiagnosticStatus"]
    array = types["diagnostic_msgs/msg/DiagnosticArray"](
        header=types["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
        status=[status_type(level=level, name=name, message=message, hardware_id="edtsc-sil",
                            values=[types["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values.items()])
                for name, level, message, values in statuses])
    return bytes(store.serialize_cdr(array, topics.DIAGNOSTICS.msgtype))


def _run_faulted(config: Config, loop: ClosedLoop, *, out: Path, progress, faults, max_steps,
                 observe: Callable | None = None) -> RunResult:
    """The run of :func:`run_inprocess` with faults: every message published that step is recorded (a core that
    did not compute leaves a gap; a foreign publisher's command goes to its topic before the integrator's), node
    statuses on a change; the metadata records the faults, the messages the stage withheld per topic
    (``edtsc.faults``, ``edtsc.fault_lost``) and what each publisher published per topic (``edtsc.published``,
    JSON {topic: {publisher: count}}: the matrix checks the bag against it). ``observe(k, published, statuses,
    withheld)`` sees every step (the fault matrix's record)."""
    from edtsc_bringup.api.faulted import FOREIGN_COMMAND, faulted_loop_steps  # imports this module
    from edtsc_common.fault_wire import kill_of, relay_plan

    values = config.values_dict()
    plant = loop.plant
    order = record_order(values)
    custom = {**run_custom_data(config, "inprocess"), "edtsc.faults": json.dumps([f.text for f in faults])}
    bag = BagRecorder(out, topics=topics.contract(values), custom=custom)
    packers = {t.name: FastSerializer(t, frame_id="map" if t is topics.GROUND_TRUTH else "base_link").serialize
               for t in order[1:]}
    clock_, timing_, diagnostics_ = topics.CLOCK.name, topics.STEP_TIMING.name, topics.DIAGNOSTICS.name
    started = time.perf_counter()
    stage = FaultStage(faults, seed=loop.run.seed, dt=CONTROL_PERIOD)
    steps = 0
    counts = _PublishCounts()
    kill = kill_of(faults, CONTROL_PERIOD)
    try:
        for k, published, statuses, withheld in faulted_loop_steps(loop, values, stage, max_steps=max_steps,
                                                                   kill=kill):
            stamp = step_stamp_ns(k)
            # (a step without a command has its own: faulted._plant_command)
            published.setdefault(timing_, StepTiming(step=k, command_age=0.0, deadline_missed=False, command_step=k))
            if observe is not None:
                observe(k, published, statuses, withheld)
            bag.write(clock_, ENCAPSULATION + CLOCK_STRUCT.pack(*divmod(stamp, 1_000_000_000)), stamp)
            counts.add(clock_, PLANT.name)
            for name in order[1:]:
                if name is topics.VOLTAGE and FOREIGN_COMMAND in published:
                    bag.write(name.name, packers[name.name](stamp, published[FOREIGN_COMMAND]), stamp)
                    counts.add(name.name, "foreign")
                if name.name in published:
                    bag.write(name.name, packers[name.name](stamp, published[name.name]), stamp)
                    counts.add(name.name, _PUBLISHER[name.name])
            if statuses:
                bag.write(diagnostics_, diagnostics_cdr(stamp, statuses), stamp)
                counts.add(diagnostics_, "engine")
            if progress is not None and k % 200 == 0:
                progress(plant.time, time.perf_counter() - started)
        steps = plant.step_index
        bag.write(diagnostics_, _final_diagnostics(loop, steps), step_stamp_ns(steps))
        counts.add(diagnostics_, "engine")
    except BaseException:
        bag.close(steps=None, extra={"edtsc.aborted": "true"})
        raise
    wall = time.perf_counter() - started
    lost = json.dumps(dict(sorted(stage.lost.items())))
    # the plant's topics must be whole, and the cores' that no withheld message silences (the integrator's: it
    # publishes every period, unless killed); the others may have gaps (the ROS recorder's rule: fault_wire)
    plan = relay_plan(tuple(f for f in faults if f.kind != "foreign.command"), CONTROL_PERIOD)
    required = tuple(topics.BY_NAME[name] for name in plan.whole_topics())
    complete = bag.close(steps=steps, extra={"edtsc.fault_lost": lost, "edtsc.published": counts.json()},
                         required=required)
    return RunResult(bag=out, steps=steps, sim_time=steps * CONTROL_PERIOD, wall_time=wall, complete=complete)


# the node that publishes each topic the engine records (node_specs: the plant's outputs and each core's)
_PUBLISHER = {**{t.name: PLANT.name for t in PLANT.outputs},
              **{t.name: spec.name for spec in CHAIN for t in spec.outputs}}


class _PublishCounts:
    """Messages published per topic and publisher, counted where each is handed to the bag."""

    def __init__(self) -> None:
        self._counts: dict[str, dict[str, int]] = {}

    def add(self, topic: str, publisher: str) -> None:
        per_topic = self._counts.setdefault(topic, {})
        per_topic[publisher] = per_topic.get(publisher, 0) + 1

    def json(self) -> str:
        return json.dumps({t: dict(sorted(p.items())) for t, p in sorted(self._counts.items())})

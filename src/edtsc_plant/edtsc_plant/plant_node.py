"""plant_node: the SIL plant (twin-track EV, tyres, motors, driver, sensors) as a ROS 2 node.

Publishes, once per 5 ms control step k (header stamp t_k = k * 5 ms, sim time): /clock, /imu/data,
/wheels/speed, /motors/feedback, /driver/input, /sim/ground_truth, and /sim/step_timing once the step's command
is applied. Subscribes only to /motors/voltage_command, the one input that moves the car (with
``command.interface: current`` to /motors/current_command instead: torque-controlled inverters, current_loop.py).
A command without the run's token (``run.command_token``, edtsc_common/command_token.py: another publisher on the
topic) is never applied; it is counted and reported on /diagnostics as ``plant/command_integrity`` (ERROR naming
the count, at the first one, then at most once a second while the count grows, and at the end) and in the plant's
own status (``foreign_commands``). In lockstep the plant keeps waiting for the integrator's command of the step.

The inverters' command timeout (edtsc_plant/command_timeout.py): a step whose command is lost runs on zero torque
(V = K_b omega_m, the back-EMF; 0 A with the current interface), reported as ``plant/command_timeout`` (ERROR
naming the command topic) and counted (``lost_commands``). In lockstep a command is lost only when the fault
relay's notice for the step names the command topic (parameter ``fault_notices``, set by the launcher when it
kills the integrator: ``node.kill@T:integrator``); the relay sends it on the plant's driver input of that step, so
it never comes before the plant waits for the step. In realtime the latest command is lost once older than
``plant.command_timeout`` on the node's ROS clock.

Clock modes (parameter run.clock):
- lockstep: step k+1 is integrated only when the command stamped t_k has arrived (bounded wait: run.command_timeout,
  then an error diagnostic and exit code 3). The run is released by a latched /sim/start from the launcher, or
  at once when run.wait_for_start is false (``ros2 run`` against your own nodes).
- realtime: a 200 Hz wall-clock timer applies the latest command (zero torque, the
  motors' back-EMF K_b omega_m, before the first one and once it is older than ``plant.command_timeout``) and
  reports the command's age and missed deadlines. Its first step waits until every reader of its topics has matched
  (the publishers are volatile: a reader matched late misses the first samples), at most REALTIME_MATCH_WAIT; the
  launcher names the graph's readers per topic (``run.expected_readers``, "topic=count"), as the plant's own
  discovery can lag.

With a recorder (``run.recorder_flow_control``, set by the launcher) the process ends, in either mode, once the
recorder's progress (/sim/recorded) says it holds every step, or after RECORDER_FINAL_WAIT: samples a lagging
recorder has not read would die with the publishers.
"""

from __future__ import annotations

import math
import struct
import sys
import time
from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.duration import Duration
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String, UInt64

from edtsc_common import topics
from edtsc_common.cdr import CLOCK_STRUCT, ENCAPSULATION, FastDeserializer, FastSerializer
from edtsc_common.command_token import CommandTokenCheck, run_token
from edtsc_common.errors import ParameterError
from edtsc_common.fault_wire import NOTICE_TOPIC, decode_notice
from edtsc_common.latency import LatencyHistogram
from edtsc_common.qos import profile_of, subscription_qos
from edtsc_common.ros_clock import RosClockNs
from edtsc_common.ros_node import (
    DIAGNOSTIC_PERIOD_STEPS,
    LATCHED_QOS,
    STEP_QOS,
    BackgroundPublisher,
    StepNode,
    message_class,
    run_node,
)
from edtsc_common.ros_params import declare_config_parameters
from edtsc_common.run import CONTROL_PERIOD, STEP_NS, RunParams, step_stamp_ns
from edtsc_common.signals import MotorVoltage, StepTiming
from edtsc_plant.command_timeout import STATUS_NAME as TIMEOUT_STATUS
from edtsc_plant.command_timeout import CommandTimeout, safe_command
from edtsc_plant.params import load_plant_params
from edtsc_plant.simulator import PlantSimulator

STEP0_RESEND_PERIOD = 1.0  # [s] wall clock
# [steps] how far lockstep may run ahead of the recorder. Bounded by Fast DDS's shared-memory transport, not by the
# 1000-deep queues: its defaults give each process a 512-descriptor port and each writer a 512 KiB segment, and
# a recorder 400 steps behind (5200 messages) overflowed them; the dropped samples then waited for the writer's
# periodic heartbeat to be repaired, a stall of seconds (docs/measurements.md). 30 steps are 390 messages.
RECORDER_MAX_LAG = 30
RECORDER_TIMEOUT = 30.0  # [s] wall clock without recorder progress while held: the recorder is gone
# [s] at the end, for the recorder to report every step before the plant ends anyway (its reliable writers' unacked
# samples go with it). 8 s, below the recorder's own 10 s done_timeout: at 2 s a ten-minute realtime soak on a loaded
# host ended with the recorder 90 steps short of every plant topic
RECORDER_FINAL_WAIT = 8.0
REALTIME_MATCH_WAIT = 5.0  # [s] wall clock: a realtime start waits at most this long for its readers to match
OUTPUTS = (topics.DRIVER, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.GROUND_TRUTH, topics.STEP_TIMING)


def _expected_readers(entries: Sequence[str]) -> dict[str, int]:
    """``run.expected_readers`` ("topic=count" each; an empty entry is none) as topic -> count."""
    readers: dict[str, int] = {}
    for entry in entries:
        if not entry:
            continue
        name, _, count = entry.rpartition("=")
        if not name or not count.isdigit():
            raise ParameterError(f"run.expected_readers: entries are 'topic=count', got {entry!r}")
        readers[name] = int(count)
    return readers


class PlantNode(StepNode):
    def __init__(self) -> None:
        super().__init__("plant", inputs=(), outputs=OUTPUTS)
        values = declare_config_parameters(self)
        self._wait_for_start = self.declare_parameter("run.wait_for_start", False).value
        # lockstep with a recorder: never run more than RECORDER_MAX_LAG steps ahead of what it has written (its
        # progress on /sim/recorded), so a slow recorder can never overflow a queue and lose a message
        self._recorder_flow_control = self.declare_parameter("run.recorder_flow_control", False).value
        # realtime under the launcher: topic -> the readers the graph has for it ("name=count"), which the start
        # awaits (_readers_matched); discovery seen from here can lag the launcher's and show fewer
        self._expected_readers = _expected_readers(self.declare_parameter("run.expected_readers", [""]).value)
        self._recorded = 0
        self._recorder_holds = 0  # times the plant waited for the recorder (diagnostics)
        self._finishing_since: float | None = None  # wall clock of the end of a run that awaits the recorder
        self._held_seconds = 0.0  # [s] wall clock spent waiting for it
        self._held_since: float | None = None
        self._run = RunParams.from_values(values, prefix="run")
        params = load_plant_params(values)
        if params.plant.ideal_yaw_moment:
            raise ParameterError("plant.ideal_yaw_moment: in-process engine only; plant_node does not subscribe "
                                 "to /control/yaw")
        self._sim = _warmed_up_simulator(params, seed=self._run.seed)
        self.open_endpoints()
        self._max_steps = round(self._run.duration / CONTROL_PERIOD) if self._run.duration > 0 else None
        self.done = Future()
        self.exit_code = 0
        self._clock_publisher = self.create_publisher(Clock, topics.CLOCK.name, STEP_QOS)
        self._imu = self.create_publisher(message_class(topics.IMU.msgtype), topics.IMU.name, STEP_QOS)
        self._imu_serialize = FastSerializer(topics.IMU).serialize
        truth_publisher, _ = self._step_publishers[topics.GROUND_TRUTH.name]
        truth_serialize = FastSerializer(topics.GROUND_TRUTH, frame_id="map").serialize  # world frame
        self._step_publishers[topics.GROUND_TRUTH.name] = (truth_publisher, truth_serialize)
        self._done_pub = self.create_publisher(UInt64, topics.DONE, LATCHED_QOS)
        self._open_command_input(values, params.plant.command_timeout)
        self._published_at = 0.0
        self._pending_timing: tuple[StepTiming, int] | None = None  # the last applied step's, not yet published
        self._background = BackgroundPublisher()  # the recorder-only topics: clock, ground truth, step timing
        # realtime: (command, its step, arrival [s] monotonic, arrival [ns] on the ROS clock)
        self._latest: tuple[MotorVoltage, int, float, int] | None = None
        self._ros_now = RosClockNs(self).now  # the command timeout's clock, read twice a step (edtsc_common.ros_clock)
        self._missed = 0
        self._latency = LatencyHistogram()  # realtime: command arrival - its sensors' publish (status_values)
        self._running = False
        self._match_timer = None  # realtime start: polls until the readers have matched (_start)
        self._match_deadline = 0.0
        if self._run.clock == "realtime":
            self._timer = self.create_timer(CONTROL_PERIOD, self._on_tick)
        else:
            self._timer = self.create_timer(0.1, self._on_watchdog)
        if self._recorder_flow_control:
            self.create_subscription(UInt64, topics.RECORDED, self._on_recorded, 10)
        if self._wait_for_start:
            self.create_subscription(UInt64, topics.START, self._on_start, LATCHED_QOS)
        else:
            self._start()

    def _open_command_input(self, values, timeout: float) -> None:
        """The command subscription, its token check and the inverters' command timeout (with ``fault_notices``
        in lockstep: the relay's notices too)."""
        # command.interface: the volts, or a torque-controlled inverter's current set-points (simulator.step)
        command_topic = topics.command_topic(values)
        self._interface = topics.command_interface(values)
        self._command_deserializer = FastDeserializer(command_topic)
        self._token_check = CommandTokenCheck(run_token(values))  # command integrity (module docstring)
        self._timeout = CommandTimeout(command_topic.name, timeout)
        # the command's QoS follows qos.profile (a bare ros2 run of the core nodes publishes it volatile: 'car')
        self.create_subscription(message_class(command_topic.msgtype), command_topic.name, self._on_command,
                                 subscription_qos(command_topic.name, profile_of(values)), raw=True)
        if self.declare_parameter("fault_notices", False).value and self._run.clock == "lockstep":
            self.create_subscription(String, NOTICE_TOPIC, self._on_notice, STEP_QOS)

    # --- lifecycle ---------------------------------------------------------------------------------
    def _on_start(self, _msg: UInt64) -> None:
        if not self._running and self._match_timer is None:
            self._start()

    def _start(self) -> None:
        if self._run.clock == "realtime" and not self._readers_matched():
            # realtime publishes the sensors volatile (qos.profile car): a sample sent before a reader has matched
            # is lost to it, and the launcher's release follows discovery, not matching (on a loaded host the
            # recorder matched up to 0.8 s later and missed the first 130-155 steps). Wait until every
            # discovered reader of each per-step topic has matched, at most REALTIME_MATCH_WAIT.
            self._match_deadline = time.monotonic() + REALTIME_MATCH_WAIT
            self._match_timer = self.create_timer(0.01, self._on_match_poll)
            return
        self._begin()

    def _on_match_poll(self) -> None:
        matched = self._readers_matched()
        if matched or time.monotonic() >= self._match_deadline:
            if not matched:
                self.get_logger().warning(f"starting with readers unmatched after {REALTIME_MATCH_WAIT:g} s: "
                                          f"{', '.join(self._unmatched())} (their first samples are lost to them)")
            self.destroy_timer(self._match_timer)
            self._match_timer = None
            self._begin()

    def _begin(self) -> None:
        self._running = True
        self._publish_outputs()  # step 0; realtime then steps on the timer, lockstep on each command

    def _readers_matched(self) -> bool:
        """Every per-step publisher has matched as many subscriptions as the graph shows for its topic (and as
        ``run.expected_readers`` names)."""
        return not self._unmatched()

    def _unmatched(self) -> list[str]:
        """The per-step topics whose publisher has matched fewer readers than expected ("name matched/wanted");
        each by the name it writes (a faulted topic's is remapped to the fault relay's input)."""
        publishers = [self._imu, *(publisher for publisher, _ in self._step_publishers.values())]
        unmatched = []
        for publisher in publishers:
            name = publisher.topic_name
            wanted = max(self.count_subscribers(name), self._expected_readers.get(name, 0))
            if publisher.get_subscription_count() < wanted:
                unmatched.append(f"{name} {publisher.get_subscription_count()}/{wanted}")
        return unmatched

    def _finish(self, *, await_recorder: bool = False) -> None:
        """End of the run: the last messages out, the final status, /sim/done; the process ends once the samples
        are delivered. With ``await_recorder`` (the normal end of a run with a recorder, either clock) that is when
        the recorder's progress says it holds every step (or after RECORDER_FINAL_WAIT); otherwise each
        publisher waits for its readers' acknowledgements, about one heartbeat round (0.2 s) each."""
        self._running = False
        self._publish_pending_timing()
        self._background.flush()  # every step's messages are out before /sim/done says how many there are
        self._last_stamp = step_stamp_ns(self._sim.step_index)
        if self._token_check.rejected:
            self.publish_extra_status("plant/command_integrity", *self._token_check.status())
        if self._timeout.lost:
            self.publish_extra_status(TIMEOUT_STATUS, *self._timeout.status())
        self.publish_status(step_stamp_ns(self._sim.step_index))  # before /sim/done: the recorder closes after it
        self._done_pub.publish(UInt64(data=self._sim.step_index))
        if await_recorder:
            self._finishing_since = time.monotonic()  # completed by _on_recorded, or by _on_watchdog's time-out
            self._end_if_recorded()
            return
        self._end()

    def _end(self, *, acknowledged: bool = False) -> None:
        # reliable delivery of the last samples before the process ends. ``acknowledged``: the recorder's progress
        # says it holds every step, but not that it has read /sim/done and the final status (a recorder stopped
        # while the run ended reads its backlog in any order: it once counted every step before /sim/done, which
        # then died with this process and left the bag without its end)
        waited = (self._done_pub, self._diagnostics) if acknowledged else self.publishers
        for publisher in waited:
            publisher.wait_for_all_acked(Duration(seconds=2.0))
        if not self.done.done():
            self.done.set_result(self._sim.step_index)

    def _end_if_recorded(self) -> None:
        if self._finishing_since is None:
            return
        if self._recorded >= self._sim.step_index:
            self._end(acknowledged=True)  # the recorder holds every step: nothing left in flight that matters
        elif time.monotonic() - self._finishing_since > RECORDER_FINAL_WAIT:
            self._end()

    def _ended(self) -> bool:
        return self._sim.finished or (self._max_steps is not None and self._sim.step_index >= self._max_steps)

    # --- one step ----------------------------------------------------------------------------------
    def _publish_outputs(self, *, resend: bool = False) -> None:
        """Step k's outputs; ``resend``: step 0 again while the graph matches (the same messages: not counted)."""
        # what the estimators and controllers wait for goes out first; clock and ground truth (recorder only)
        # after, so their cost overlaps with the graph's work on the step
        stamp = step_stamp_ns(self._sim.step_index)
        imu, wheels, feedback = self._sim.sensors()
        self._imu.publish(self._imu_serialize(stamp, imu))
        self._publish(topics.WHEELS, wheels, stamp)
        self._publish(topics.MOTOR_FEEDBACK, feedback, stamp)
        self._publish(topics.DRIVER, self._sim.driver_input(), stamp)
        self._published_at = time.monotonic()
        self._publish_pending_timing()
        background = self._background.publish
        background(self._clock_publisher, ENCAPSULATION + CLOCK_STRUCT.pack(*divmod(stamp, 1_000_000_000)))
        truth_publisher, truth_serialize = self._step_publishers[topics.GROUND_TRUTH.name]
        background(truth_publisher, truth_serialize(stamp, self._sim.ground_truth()))
        if not resend:
            for topic in (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER, topics.CLOCK,
                          topics.GROUND_TRUTH):
                self.published.add(topic.name)

    def _publish_pending_timing(self) -> None:
        if self._pending_timing is not None:
            timing, stamp = self._pending_timing
            self._pending_timing = None
            publisher, serialize = self._step_publishers[topics.STEP_TIMING.name]
            self._background.publish(publisher, serialize(stamp, timing))
            self.published.add(topics.STEP_TIMING.name)

    def _publish(self, topic: topics.Topic, value: object, stamp: int) -> None:
        publisher, serialize = self._step_publishers[topic.name]
        publisher.publish(serialize(stamp, value))

    def _apply(self, command: MotorVoltage, command_step: int, age: float, missed: bool) -> None:
        step = self._sim.step_index
        timing = StepTiming(step=step, command_age=age, deadline_missed=missed, command_step=max(command_step, 0))
        # recorder-only, so it goes out after the next step's chain inputs, off the lockstep critical path
        self._pending_timing = (timing, step_stamp_ns(step))
        self._sim.step(command)
        if self._sim.step_index % DIAGNOSTIC_PERIOD_STEPS == 0:  # once a second of sim time: the launcher's progress
            self.publish_status(step_stamp_ns(self._sim.step_index))
        if self._sim.rejected_commands:
            self.set_status(DiagnosticStatus.WARN,
                            f"{self._sim.rejected_commands} non-finite command(s) replaced by zero torque")

    def _on_command(self, raw: bytes) -> None:
        try:
            stamp, command = self._command_deserializer.deserialize(raw)
        except struct.error:
            self.malformed_messages += 1
            return
        if not self._token_check.accept(command):
            self._report_foreign_commands()
            return
        if self._run.clock == "realtime":
            arrival = time.monotonic()
            if self._running and stamp == step_stamp_ns(self._sim.step_index):  # answers the sensors just sent
                self._latency.add(arrival - self._published_at)
            self._latest = (command, stamp // STEP_NS, arrival, self._ros_now())
            return
        if not self._running or stamp != step_stamp_ns(self._sim.step_index):
            return  # not the command of the step being waited for (a late duplicate)
        self._timeout.applied(self._sim.step_index)
        self._apply(command, self._sim.step_index, time.monotonic() - self._published_at, False)
        self._report_timeout()
        self._next_step()

    def _on_notice(self, msg: String) -> None:
        """Lockstep with the integrator killed: the relay's notice that a step's command will not come."""
        try:
            stamp, withheld = decode_notice(msg.data)
        except ValueError:
            self.malformed_messages += 1
            return
        if self._timeout.topic not in withheld:
            return
        self._timeout.withhold(stamp // STEP_NS)
        step = self._sim.step_index
        if self._running and self._held_since is None and self._timeout.withheld(step):
            self._timeout.lose(step)  # the inverters' command timeout: zero torque for this step
            self._apply(safe_command(self._sim, self._interface), -1, -1.0, True)
            self._report_timeout()
            self._next_step()

    def _next_step(self) -> None:
        """After a lockstep step: end the run, wait for the recorder, or publish the next step's outputs."""
        if self._ended():
            self._finish(await_recorder=self._recorder_flow_control)
        elif self._recorder_flow_control and self._sim.step_index - self._recorded > RECORDER_MAX_LAG:
            self._held_since = time.monotonic()  # resumed by _on_recorded
            self._recorder_holds += 1
        else:
            self._publish_outputs()

    def _report_timeout(self) -> None:
        """``plant/command_timeout`` on /diagnostics when :meth:`CommandTimeout.report_due` says so (the stamp: the
        step just applied)."""
        step = self._sim.step_index - 1
        if self._timeout.report_due(step):
            level, message, values = self._timeout.status()
            self._last_stamp = step_stamp_ns(step)
            # two call sites: rclpy's logger fixes the severity of each call site at its first call and raises
            # if it changes (ValueError), which ended a realtime run whose timeout ERROR was followed by a WARN
            if level == 2:
                self.get_logger().error(message)
            else:
                self.get_logger().warning(message)
            self.publish_extra_status(TIMEOUT_STATUS, level, message, values)

    def _report_foreign_commands(self) -> None:
        """``plant/command_integrity`` on /diagnostics when :meth:`CommandTokenCheck.report_due` says so."""
        if self._token_check.report_due(self._sim.step_index):
            level, message, values = self._token_check.status()
            self._last_stamp = step_stamp_ns(self._sim.step_index)  # publish_extra_status's stamp: the step waited for
            self.get_logger().error(message)
            self.publish_extra_status("plant/command_integrity", level, message, values)

    def _on_recorded(self, msg: UInt64) -> None:
        self._recorded = max(self._recorded, int(msg.data))
        self._end_if_recorded()
        if self._held_since is not None and self._sim.step_index - self._recorded <= RECORDER_MAX_LAG // 2:
            self._held_seconds += time.monotonic() - self._held_since
            self._held_since = None
            self._publish_outputs()

    def _on_watchdog(self) -> None:
        if self._finishing_since is not None:
            self._end_if_recorded()
            return
        if self._held_since is not None:
            if time.monotonic() - self._held_since > RECORDER_TIMEOUT:
                message = f"the recorder stopped at step {self._recorded} (no progress for {RECORDER_TIMEOUT:g} s)"
                self.get_logger().error(message)
                self.set_status(DiagnosticStatus.ERROR, message)
                self.exit_code = 3
                self._finish()
            return
        waited = time.monotonic() - self._published_at
        if self._running and self._sim.step_index == 0 and waited > STEP0_RESEND_PERIOD:
            # discovery can lag the launcher's view of the graph by a moment; step 0 is re-sent until answered
            # (every node and the recorder keep the first copy of a stamp only)
            self._publish_outputs(resend=True)
            return
        if self._running and waited > self._run.command_timeout:
            message = (f"no /motors/voltage_command for step {self._sim.step_index} within "
                       f"{self._run.command_timeout:g} s (lockstep); stopping")
            self.get_logger().error(message)
            self.set_status(DiagnosticStatus.ERROR, message)
            self.exit_code = 3
            self._finish()

    def _on_tick(self) -> None:
        if not self._running:
            self._end_if_recorded()  # the end of a run that awaits the recorder: its time-out (RECORDER_FINAL_WAIT)
            return
        now = time.monotonic()
        step = self._sim.step_index
        if self._latest is None:  # nothing has started yet: zero torque, not a lost command
            command, command_step, age = self._sim.zero_torque_command(), -1, math.inf
        elif self._timeout.expired(self._ros_now(), self._latest[3]):
            self._timeout.lose(step)  # the inverters' command timeout (module docstring)
            command, command_step, age = safe_command(self._sim, self._interface), -1, math.inf
        else:
            command, command_step, arrival, _ = self._latest
            age = now - arrival
            self._timeout.applied(step)
        missed = command_step != step or age > self._run.realtime_deadline
        self._missed += int(missed and step > 0)
        self._apply(command, command_step, age if math.isfinite(age) else -1.0, missed)
        self._report_timeout()
        if self._ended():
            # with a recorder, the process ends only once it holds every step: a recorder below the control path's
            # priority (--rt-priority) or on a slow host lags, and the samples it has not read die with the writer
            self._finish(await_recorder=self._recorder_flow_control)
            return
        self._publish_outputs()

    def status_values(self) -> dict[str, str]:
        values = super().status_values()
        values.update(step=str(self._sim.step_index), missed_deadlines=str(self._missed),
                      rejected_commands=str(self._sim.rejected_commands), clock=self._run.clock,
                      foreign_commands=str(self._token_check.rejected), lost_commands=str(self._timeout.lost),
                      recorder_holds=str(self._recorder_holds), recorder_hold_time=f"{self._held_seconds:.3f}")
        if self._run.clock == "realtime":  # sensors out -> answering command in, wall clock [ms]
            values.update(command_latency_p50_ms=f"{1e3 * self._latency.percentile(50):.1f}",
                          command_latency_p99_ms=f"{1e3 * self._latency.percentile(99):.1f}",
                          command_latency_samples=str(self._latency.count))
        return values


def _warmed_up_simulator(params, *, seed: int) -> PlantSimulator:
    """A fresh plant after one step of a throw-away one: numba compiles (or loads its cache) here, not in the
    first real step, which in realtime mode would stall the 200 Hz timer."""
    warm_up = PlantSimulator(params, seed=seed)
    warm_up.sensors()
    warm_up.driver_input()
    warm_up.ground_truth()
    warm_up.step(MotorVoltage(left=0.0, right=0.0))
    return PlantSimulator(params, seed=seed)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("plant_node", PlantNode, args))


if __name__ == "__main__":
    main()

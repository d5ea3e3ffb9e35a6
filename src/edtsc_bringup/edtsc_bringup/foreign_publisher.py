"""foreign_publisher: a second, foreign publisher on /motors/voltage_command (issue 15's ``foreign.command@T:D``).

A process of its own on the run's ROS domain, as a forgotten test node or a second stack would be. It follows the
plant's /clock and, for every control step whose sim time t is in [``start``, ``start`` + ``duration``), publishes
:func:`edtsc_common.faults.foreign_command` stamped t (the step the lockstep plant is waiting for: the worst case),
with ``run_token`` (default 0: none) on the command's QoS of ``qos.profile`` (it matches the plant's reader). It
ends once its window is over, after its messages are acknowledged, and reports how many it published (its
``published`` count, on stdout and as a ``foreign_publisher`` status on /diagnostics), so that a bag can be checked
against it. With ``linger`` it stays up after its window until SIGINT instead: the graph engine
(api/graph.py, ``--fault foreign.command``) starts it so, without the acknowledgement waits before an exit: they
outlasted the run's end and its final /diagnostics status reached the recorder after the bag was closed. The
in-process engine publishes the same command (api/faulted.py).

Parameters: ``start`` [s] and ``duration`` [s] of sim time, ``run_token`` [-], ``qos.profile`` (lockstep | car),
``motor.supply_voltage`` [V] (config/'s by default), ``linger`` (bool, default false).
"""

from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from edtsc_common import qos, topics
from edtsc_common.cdr import FastSerializer
from edtsc_common.config import load_config
from edtsc_common.errors import ParameterError
from edtsc_common.faults import foreign_command
from edtsc_common.published_counts import PublishedCounts
from edtsc_common.ros_node import STEP_QOS, message_class, run_node
from edtsc_common.run import STEP_NS
from edtsc_common.signals import MotorVoltage

__all__ = ["ForeignPublisher", "main"]


class ForeignPublisher(Node):
    """The foreign publisher (module docstring)."""

    def __init__(self) -> None:
        super().__init__("foreign_publisher")
        start = float(self.declare_parameter("start", 0.0).value)
        duration = float(self.declare_parameter("duration", math.inf).value)
        token = int(self.declare_parameter("run_token", 0).value)
        self._linger = bool(self.declare_parameter("linger", False).value)
        self._counts_file = self.declare_parameter("published_counts_file", "").value  # edtsc_common.published_counts
        profile = self.declare_parameter("qos.profile", "lockstep").value
        supply = float(self.declare_parameter(
            "motor.supply_voltage", float(load_config().values_dict()["motor.supply_voltage"])).value)
        if not (math.isfinite(start) and start >= 0.0):
            raise ParameterError(f"start: must be a finite number >= 0, got {start!r}")
        if not duration > 0.0:
            raise ParameterError(f"duration: must be > 0, got {duration!r}")
        if not 0 <= token < 2**64:
            raise ParameterError(f"run_token: must be in 0..2^64-1, got {token!r}")
        self._first = round(start * 1e9 / STEP_NS)  # the window in whole steps, as FaultSpec.active
        self._end = math.inf if math.isinf(duration) else self._first + round(duration * 1e9 / STEP_NS)
        self._command = MotorVoltage(*foreign_command(supply, token))
        self._serialize = FastSerializer(topics.VOLTAGE).serialize
        self._publisher = self.create_publisher(message_class(topics.VOLTAGE.msgtype), topics.VOLTAGE.name,
                                                qos.publisher_qos(topics.VOLTAGE.name, profile))
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name, 100)
        self.create_subscription(Clock, topics.CLOCK.name, self._on_clock, STEP_QOS)
        self.published = 0
        self._last_step = -1
        self._finished = False
        self.done = Future()

    def _on_clock(self, clock: Clock) -> None:
        step = (clock.clock.sec * 1_000_000_000 + clock.clock.nanosec) // STEP_NS
        if step <= self._last_step or self._finished:
            return  # a re-sent step 0, or after the window
        self._last_step = step
        if self._first <= step < self._end:
            self._publisher.publish(self._serialize(step * STEP_NS, self._command))
            self.published += 1
        elif step >= self._end:
            self._finish(step)

    def _finish(self, step: int) -> None:
        if not self._linger:  # about to exit: the commands acknowledged first
            self._publisher.wait_for_all_acked(Duration(seconds=2.0))
        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(step * STEP_NS, 1_000_000_000)
        array.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name="foreign_publisher",
                                         message=f"published {self.published} command(s)", hardware_id="edtsc-sil",
                                         values=[KeyValue(key="published", value=str(self.published))])]
        self._diagnostics.publish(array)
        print(f"foreign_publisher: published {self.published}", flush=True)
        self._finished = True
        if not self._linger:  # (lingering: no wait here, the run may end before an acknowledgement comes)
            self._diagnostics.wait_for_all_acked(Duration(seconds=1.0))
            self.done.set_result(self.published)

    def close(self) -> None:
        """On every exit path (also Ctrl-C before the window ended): the count so far on stdout, and in
        ``published_counts_file`` if one is set."""
        if not self._finished:
            print(f"foreign_publisher: published {self.published}", flush=True)
        if self._counts_file:
            counts = PublishedCounts(self.get_name())
            counts.add(topics.VOLTAGE.name, self.published)
            counts.write(self._counts_file)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("foreign_publisher", ForeignPublisher, args))


if __name__ == "__main__":
    main()

"""A node's ROS clock in integer nanoseconds, cheap enough to read on every message.

rclpy's ``Clock.now()`` takes the clock's lock and builds a ``Time`` on every call. The composed stack's input
watchdogs read it for every message every node receives (about 20 times a step), and a realtime profile of
``edtsc_stack`` found 17 % of its Python time there (docs/measurements.md). A node's clock is ROS time, and while
``use_sim_time`` is off (a car, a realtime SIL run) ROS time *is* the system clock: rcl reads CLOCK_REALTIME,
as ``time.time_ns()`` does. So :class:`RosClockNs` reads the system clock directly then, and the ROS clock
itself while simulated time is on (bag playback with /clock). It follows a ``use_sim_time`` change at run time
through the node's post-set parameter callback, which runs after rclpy's TimeSource has switched the clock.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["RosClockNs"]


class RosClockNs:
    """``now()`` [ns] on ``node``'s clock (module docstring)."""

    def __init__(self, node: Node) -> None:
        self._clock = node.get_clock()
        self._system = False
        self._refresh()
        node.add_post_set_parameters_callback(self._on_parameters_set)

    @property
    def reads_system_clock(self) -> bool:
        """True while the ROS clock is the system clock (``use_sim_time`` off): read as ``time.time_ns()``."""
        return self._system

    def now(self) -> int:
        """The node's ROS time [ns]."""
        return time.time_ns() if self._system else self._clock.now().nanoseconds

    def _refresh(self) -> None:
        clock = self._clock
        self._system = clock.clock_type == ClockType.SYSTEM_TIME or (
            clock.clock_type == ClockType.ROS_TIME and not clock.ros_time_is_active)

    def _on_parameters_set(self, parameters: Sequence[Parameter]) -> None:
        if any(parameter.name == "use_sim_time" for parameter in parameters):
            self._refresh()

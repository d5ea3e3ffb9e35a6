"""RosClockNs against rclpy's own Clock.now(): the same time on system time, the simulated time once
``use_sim_time`` is set at run time, and the system time again when it is cleared."""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.clock import ClockType
from rclpy.parameter import Parameter
from rclpy.time import Time

from edtsc_common.ros_clock import RosClockNs

pytestmark = pytest.mark.ros

SIM_NS = 1_234_567_890  # a /clock value far from the system time


@pytest.fixture()
def node():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("ros_clock_test", context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_on_system_time_it_reads_what_the_ros_clock_reads(node) -> None:
    reader = RosClockNs(node)
    assert node.get_clock().clock_type == ClockType.ROS_TIME and reader.reads_system_clock
    before = node.get_clock().now().nanoseconds
    now = reader.now()
    after = node.get_clock().now().nanoseconds
    assert before <= now <= after  # the same clock (CLOCK_REALTIME), read between two rclpy reads


def test_use_sim_time_set_at_run_time_switches_it_to_the_simulated_clock_and_back(node) -> None:
    reader = RosClockNs(node)
    node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
    assert not reader.reads_system_clock
    node.get_clock().set_ros_time_override(Time(nanoseconds=SIM_NS))  # what a /clock message does
    assert reader.now() == SIM_NS == node.get_clock().now().nanoseconds
    node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, False)])
    assert reader.reads_system_clock
    assert abs(reader.now() - time.time_ns()) < 1_000_000_000  # system time again, not the frozen sim time

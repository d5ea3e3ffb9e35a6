"""A core node under ``sync.policy latest`` hands its core the stamps' measured period (CoreNode.compute ->
``core.set_dt``), so a car's jittered stamps integrate with the true step; under ``exact`` it does not."""

from __future__ import annotations

import dataclasses

import pytest
import rclpy

from edtsc_common import signals as W
from edtsc_common.core_node import CoreNode
from edtsc_common.node_specs import by_name

pytestmark = pytest.mark.ros
MS = 1_000_000


@pytest.fixture
def ros(isolated_ros_domain):
    def start(*parameters: str):
        args = ["--ros-args"]
        for p in parameters:
            args += ["-p", p]
        rclpy.init(args=args)

    yield start
    rclpy.shutdown()


def _drive(node: CoreNode, stamps: list[int], error: float) -> None:
    """The yaw controller's inputs at each stamp (its trigger, the lateral estimate, last), straight at 20 m/s
    with a constant yaw-rate error ``error`` [rad/s]."""
    omega = 20.0 / 0.23
    for stamp in stamps:
        node.receive("imu", stamp, W.ImuReading(yaw_rate=error, ax=0.0, ay=0.0))
        node.receive("driver", stamp, W.DriverInput(steering_angle=0.0, throttle=0.3, voltage_demand=100.0))
        node.receive("wheels", stamp, W.WheelSpeeds(omega, omega, omega, omega))
        node.receive("traction", stamp, W.TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0))
        # the observer's yaw rate agrees with the gyro (the default yaw_rate_source blends the two)
        node.receive("lateral", stamp, dataclasses.replace(W.WARM_UP_LATERAL, yaw_rate=error))


def test_latest_steps_integrate_over_the_measured_stamps(ros):
    ros("sync.policy:=latest")
    node = CoreNode(by_name("yaw_controller"))
    stamps = [0]
    for k in range(60):  # 4 ms and 6 ms apart, alternately
        stamps.append(stamps[-1] + (4 if k % 2 == 0 else 6) * MS)
    _drive(node, stamps, 0.01)
    core = node.core
    assert core.dt == pytest.approx(0.006)  # the last step's stamp difference
    # the first step has no previous stamp: the configured 5 ms; the rest their stamps' differences
    assert core.integral == pytest.approx(0.01 * (0.005 + (stamps[-1] - stamps[0]) * 1e-9), rel=1e-9)
    node.destroy_node()


def test_exact_steps_keep_the_configured_period(ros):
    ros("sync.policy:=exact")
    node = CoreNode(by_name("yaw_controller"))
    stamps = [k * 5 * MS for k in range(40)]
    _drive(node, stamps, 0.01)
    assert node.core.dt == 0.005
    assert node.core.integral == pytest.approx(0.01 * 0.005 * 40, rel=1e-9)
    node.destroy_node()

"""The realtime plant's first step waits for the readers the launcher names (``run.expected_readers``).

The realtime plant publishes volatile: a reader matched after a sample was sent never gets it. The plant's own
discovery can lag the launcher's view of the graph, so counting the readers it sees was not enough: a fresh CI
host's recorder matched 1.5 s late and its bag lacked the first 307 of 400 steps. Here the one reader joins a
second after the plant has started, and must still receive step 0.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu

from edtsc_bringup.api.graph import executable_path, reserved_domain_id
from edtsc_bringup.bagio.types import cdr_stamp_ns
from edtsc_common import topics

pytestmark = pytest.mark.ros

READER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000,
                        durability=DurabilityPolicy.VOLATILE)


def test_a_realtime_plant_told_of_a_reader_waits_for_it_and_the_reader_gets_step_zero(tmp_path: Path) -> None:
    with reserved_domain_id() as domain:
        env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        args = [str(executable_path("edtsc_plant", "plant_node")), "--ros-args", "-p", "run.clock:=realtime",
                "-p", "run.duration:=0.5", "-p", f"run.expected_readers:=[{topics.IMU.name}=1]"]
        with open(tmp_path / "plant.log", "wb") as log:
            plant = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT)
        context = rclpy.Context()
        try:
            rclpy.init(context=context, domain_id=domain)
            node = rclpy.create_node("late_reader", context=context)
            deadline = time.monotonic() + 60
            while node.count_publishers(topics.IMU.name) == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            # the plant is up and polls for its reader; without the wait it would have run its 0.5 s by now
            time.sleep(1.5)
            stamps: list[int] = []
            node.create_subscription(Imu, topics.IMU.name, lambda raw: stamps.append(cdr_stamp_ns(raw)),
                                     READER_QOS, raw=True)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            deadline = time.monotonic() + 60
            while len(stamps) < 100 and time.monotonic() < deadline and plant.poll() is None:
                executor.spin_once(timeout_sec=0.05)
            assert plant.poll() in (None, 0), (tmp_path / "plant.log").read_text()
            assert stamps, "no IMU sample reached the reader"
            assert stamps[0] == 0, f"the reader's first sample is step {stamps[0] // 5_000_000}"
            assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
        finally:
            if context.ok():
                rclpy.shutdown(context=context)
            plant.terminate()
            plant.wait(timeout=30)

"""Command integrity over ROS (issue 15): plant_node and a second process publishing /motors/voltage_command.

The foreign publisher (edtsc_bringup.foreign_publisher, its own process on the same domain) sends the hostile
0 V / full-supply command, without the run's token, for 2 s of the plant's realtime run; nothing else commands
the plant, so it holds zero torque (K_b omega_m) throughout. Asserted: the plant rejects and counts every foreign
message (lossless QoS on both ends: the count is exact), says so on /diagnostics (``plant/command_integrity``
ERROR naming the count, and ``foreign_commands`` in its own status), and the motors carry no current. The same
publisher given the plant's token moves the motors to the inverter's current limit: the check is what stops it;
and once it stops publishing, the plant's command timeout (``plant.command_timeout`` on the ROS clock,
edtsc_plant.command_timeout) takes the motors back to zero torque and reports ``plant/command_timeout``.
"""

from __future__ import annotations

import re
import subprocess
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from edtsc_bringup.api.graph import executable_path
from edtsc_common import topics
from edtsc_common.cdr import FastDeserializer
from edtsc_common.command_token import derived_token
from edtsc_common.ros_node import STEP_QOS, message_class

pytestmark = [pytest.mark.ros, pytest.mark.long]  # two realtime plant runs of 4 s plus start-up: ~40 s here

DURATION = 4.0  # [s] the plant's realtime run
WINDOW = ("1.0", "2.0")  # foreign.command@1:2


class _Observer(Node):
    def __init__(self) -> None:
        super().__init__("foreign_command_observer")
        self.statuses: list = []
        self.max_current = 0.0
        self.last_current = 0.0
        self._truth = FastDeserializer(topics.GROUND_TRUTH)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, self._on_diagnostics, 100)
        self.create_subscription(message_class(topics.GROUND_TRUTH.msgtype), topics.GROUND_TRUTH.name,
                                 self._on_truth, STEP_QOS, raw=True)

    def _on_diagnostics(self, array: DiagnosticArray) -> None:
        self.statuses.extend(array.status)

    def _on_truth(self, raw: bytes) -> None:
        truth = self._truth.deserialize(raw)[1]
        self.last_current = max(abs(i) for i in truth.motor_current)
        self.max_current = max(self.max_current, self.last_current)


def _run(token: int) -> tuple[_Observer, int]:
    """Plant (realtime, lossless QoS) and the foreign publisher with ``token``; (observer, messages published)."""
    common = ["-p", "qos.profile:=lockstep", "-p", "scenario.name:=dlc100"]
    rclpy.init()
    observer = _Observer()
    plant = subprocess.Popen([str(executable_path("edtsc_plant", "plant_node")), "--ros-args", *common,
                              "-p", "run.clock:=realtime", "-p", f"run.duration:={DURATION}"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    foreign = subprocess.Popen([str(executable_path("edtsc_bringup", "foreign_publisher")), "--ros-args", *common,
                                "-p", f"start:={WINDOW[0]}", "-p", f"duration:={WINDOW[1]}",
                                "-p", f"run_token:={token}"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120.0
        while plant.poll() is None and time.monotonic() < deadline:
            rclpy.spin_once(observer, timeout_sec=0.05)
        end = time.monotonic() + 1.0  # the plant's last statuses
        while time.monotonic() < end:
            rclpy.spin_once(observer, timeout_sec=0.05)
        assert plant.returncode == 0, plant.communicate()[1]
        out, err = foreign.communicate(timeout=30)
        assert foreign.returncode == 0, err
    finally:
        for process in (plant, foreign):
            if process.poll() is None:
                process.kill()
                process.wait()
        observer.destroy_node()
        rclpy.shutdown()
    published = int(re.search(r"foreign_publisher: published (\d+)", out).group(1))
    return observer, published


def test_the_plant_rejects_counts_and_reports_a_foreign_publisher(isolated_ros_domain: int) -> None:
    observer, published = _run(token=0)
    assert published >= 300  # 400 steps in the window; the publisher may match the plant a moment late
    integrity = [s for s in observer.statuses if s.name == "plant/command_integrity"]
    assert integrity and all(s.level == b"\x02" for s in integrity)  # ERROR
    final = {v.key: v.value for v in integrity[-1].values}
    assert final["rejected_commands"] == str(published)  # every foreign message counted (lossless QoS)
    assert integrity[-1].message.startswith(f"{published} command(s) on /motors/voltage_command without")
    plant = [{v.key: v.value for v in s.values} for s in observer.statuses if s.name == "plant"]
    assert plant[-1]["foreign_commands"] == str(published)
    assert not [s for s in observer.statuses if s.name == "plant/command_timeout"]  # no command ever: none lost
    # [A] zero torque held: the 0 V / 300 V command never reached a motor. Not 0: the held back-EMF is the shaft's at
    # the step's start and the coasting wheel slows within the 5 ms hold (a few amperes); applied, it is 400 A
    assert observer.max_current < 50.0


def test_the_same_publisher_with_the_plants_token_drives_the_motors(isolated_ros_domain: int) -> None:
    observer, published = _run(token=derived_token("dlc100", "fis", 1))  # the plant's: config/'s mode and seed
    assert published >= 300
    assert not [s for s in observer.statuses if s.name == "plant/command_integrity"]
    assert observer.max_current > 300.0  # [A] 0 V at speed brakes at the inverter's 400 A limit
    # the publisher stops at 3 s, 1 s before the plant's end: its last command ages past plant.command_timeout
    # (0.1 s) and the inverters go to zero torque (V = K_b omega_m), reported and counted
    timeouts = [s for s in observer.statuses if s.name == "plant/command_timeout"]
    assert timeouts and timeouts[0].level == b"\x02" and topics.VOLTAGE.name in timeouts[0].message
    lost = int({v.key: v.value for v in timeouts[-1].values}["lost_commands"])
    plant = [{v.key: v.value for v in s.values} for s in observer.statuses if s.name == "plant"]
    assert lost > 0 and plant[-1]["lost_commands"] == str(lost)
    assert observer.last_current < 50.0  # [A] zero torque again at the end (the coasting hold's few amperes)

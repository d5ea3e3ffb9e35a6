"""The realtime plant's command-timeout report: an ERROR followed by a WARN must not end the run.

rclpy's logger fixes the severity of each call site at its first call and raises ValueError ("Logger severity
cannot be changed between calls") if a later call from the same line uses another. ``PlantNode._report_timeout``
logged both levels from one line, which killed a realtime plant when commands came back after a timeout.
"""

from __future__ import annotations

import types

import rclpy.logging

from edtsc_plant.command_timeout import CommandTimeout
from edtsc_plant.plant_node import PlantNode


def test_an_error_then_a_warning_of_the_timeout_both_log_and_publish():
    timeout = CommandTimeout("/motors/voltage_command", 0.1)
    published: list[tuple[int, str]] = []
    logger = rclpy.logging.get_logger("plant_timeout_report_test")
    plant = types.SimpleNamespace(_sim=types.SimpleNamespace(step_index=0), _timeout=timeout, _last_stamp=0,
                                  get_logger=lambda: logger,
                                  publish_extra_status=lambda name, level, message, values:
                                  published.append((level, message)))
    for step in range(1, 4):  # three steps on zero torque: the ERROR
        timeout.lose(step)
        plant._sim.step_index = step + 1
        PlantNode._report_timeout(plant)
    timeout.applied(4)  # the command is back: the WARN
    plant._sim.step_index = 5
    PlantNode._report_timeout(plant)
    levels = [level for level, _ in published]
    assert 2 in levels and levels[-1] == 1, published

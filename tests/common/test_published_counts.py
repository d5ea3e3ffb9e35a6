"""The publishers' count files of a ROS run (edtsc_common.published_counts): one node's counts written atomically,
the union of several as the bag's ``edtsc.published`` ({topic: {node: count}}), absent files named."""

from __future__ import annotations

import json
from pathlib import Path

from edtsc_common.published_counts import PublishedCounts, merge


def test_counts_are_written_whole_and_merged_per_topic_and_node(tmp_path: Path) -> None:
    plant, relay = PublishedCounts("plant"), PublishedCounts("fault_relay")
    for _ in range(3):
        plant.add("/imu/data")
    plant.add("/clock", 3)
    relay.add("/motors/voltage_command", 2)
    plant.write(tmp_path / "plant.json")
    relay.write(tmp_path / "relay.json")
    assert not list(tmp_path.glob("*.tmp"))  # written through a temporary file, renamed
    assert json.loads((tmp_path / "plant.json").read_text()) == {
        "node": "plant", "published": {"/clock": 3, "/imu/data": 3}}
    published, missing = merge([tmp_path / "plant.json", tmp_path / "relay.json", tmp_path / "killed.json"])
    assert published == {"/clock": {"plant": 3}, "/imu/data": {"plant": 3},
                         "/motors/voltage_command": {"fault_relay": 2}}
    assert missing == [str(tmp_path / "killed.json")]


def test_two_publishers_of_one_topic_are_kept_apart(tmp_path: Path) -> None:
    integrator, foreign = PublishedCounts("integrator"), PublishedCounts("foreign_publisher")
    integrator.add("/motors/voltage_command", 600)
    foreign.add("/motors/voltage_command", 100)
    integrator.write(tmp_path / "a.json")
    foreign.write(tmp_path / "b.json")
    published, missing = merge([tmp_path / "a.json", tmp_path / "b.json"])
    assert published == {"/motors/voltage_command": {"foreign_publisher": 100, "integrator": 600}} and not missing

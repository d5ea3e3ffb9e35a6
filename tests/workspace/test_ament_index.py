"""Every package is registered in the ament index and every node executable is where ``ros2 run`` looks."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_packages_with_prefixes

from edtsc_bringup.api.graph import GRAPH, executable_path

PACKAGES = ("edtsc_msgs", "edtsc_common", "edtsc_plant", "edtsc_estimators", "edtsc_control", "edtsc_bringup")
EXECUTABLES = {
    "edtsc_plant": ("plant_node",),
    "edtsc_estimators": ("torque_observer_node", "lateral_estimator_node"),
    "edtsc_control": ("yaw_controller_node", "slip_controller_node", "integrator_node"),
    "edtsc_bringup": ("edtsc", "recorder_node", "player_node", "edtsc_stack", "car_adapter",
                      "foreign_publisher"),
}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_is_in_the_ament_index(package: str) -> None:
    assert package in get_packages_with_prefixes()
    share = Path(get_package_share_directory(package))
    assert (share / "package.xml").is_file()


@pytest.mark.parametrize(("package", "executable"), [(p, e) for p, es in EXECUTABLES.items() for e in es])
def test_node_executable_is_found_the_way_ros2_run_finds_it(package: str, executable: str) -> None:
    # ros2run: get_package_prefix(package) / "lib" / package / executable, must be an executable file
    path = Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK), path
    assert executable_path(package, executable) == path


def test_launcher_graph_uses_only_indexed_executables() -> None:
    for spec in GRAPH:
        assert spec.executable in EXECUTABLES[spec.package]


def test_config_is_installed_into_share() -> None:
    share = Path(get_package_share_directory("edtsc_common")) / "config"
    assert (share / "vehicle.yaml").is_file() and (share / "motor.yaml").is_file()


def test_launch_file_is_installed() -> None:
    share = Path(get_package_share_directory("edtsc_bringup"))
    assert (share / "launch" / "sil.launch.py").is_file()

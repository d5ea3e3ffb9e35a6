"""The ``edtsc`` command: help lists the subcommands; misuse is one line on stderr and exit code 2."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest


def _edtsc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    exe = shutil.which("edtsc")
    assert exe, "edtsc is on PATH after `source env.sh`"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=120, cwd=cwd)


def test_help_lists_every_subcommand() -> None:
    result = _edtsc("--help")
    assert result.returncode == 0
    for command in ("sim", "report", "bench", "demo"):
        assert command in result.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("sim", "--scenario", "dlc40", "--mode", "turbo", "--out", "x"), "invalid choice"),
        (("sim", "--scenario", "dlc40", "--engine", "inprocess", "--set", "vehicle.mas=270", "--out", "x"),
         "vehicle.mas"),
        (("sim", "--scenario", "dlc40", "--engine", "inprocess", "--set", "vehicle.mass=-1", "--out", "x"),
         "vehicle.mass"),
        (("sim", "--scenario", "nowhere", "--engine", "inprocess", "--out", "x"), "nowhere"),
        (("report", "no/such/bag"), "no/such/bag"),
        (("sim", "--engine", "inprocess", "--fault", "imu.melt@1:1", "--out", "x"), "--fault imu.melt@1:1"),
        (("sim", "--engine", "inprocess", "--fault", "imu.dropout@1:0", "--out", "x"), "D must be > 0"),
        (("sim", "--engine", "inprocess", "--fault", "node.kill@1:integrator", "--fault", "node.kill@2:integrator",
          "--out", "x"), "one node.kill per run"),
        (("sim", "--engine", "ros", "--fault", "foreign.command@1:1", "--fault", "foreign.command@2:1", "--out", "x"),
         "one foreign.command per ROS run"),
        (("sim", "--engine", "ros", "--set", "command.interface=current", "--fault", "foreign.command@1:1",
          "--out", "x"), "needs command.interface voltage"),
        (("sim", "--engine", "ros", "--set", "command.interface=current", "--fault", "node.kill@1:integrator",
          "--out", "x"), "needs command.interface voltage"),
        (("sim", "--engine", "ros", "--compose", "stack", "--fault", "imu.dropout@1:1", "--out", "x"),
         "--compose none"),
        (("sim", "--engine", "ros", "--fault", "node.kill@1:yaw_controller", "--fault", "node.kill@2:slip_controller",
          "--out", "x"), "one node.kill per run"),
        (("sim", "--engine", "inprocess", "--set", "fallback.recovery_rate=0", "--out", "x"),
         "fallback.recovery_rate"),
        (("frobnicate",), "invalid choice"),
    ],
)
def test_misuse_is_one_line_and_exit_code_2(args: tuple[str, ...], needle: str, tmp_path: Path) -> None:
    result = _edtsc(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert needle in lines[0]
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.partial").exists()

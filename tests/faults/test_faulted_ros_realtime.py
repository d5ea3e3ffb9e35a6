"""Faults in a realtime run of the seven-process ROS graph (issue 15): the fault relay on the run's QoS.

A realtime run is not deterministic: how many deadlines a host misses is its speed and scheduling, and a starved
node goes to its fallback on its own (README, "Realtime"). So these tests assert what the fault itself causes and
what holds on any host: the relay withholds exactly the fault's messages (its lost counts), the IMU's readers name the
stale input, the integrator's level on each /control/fis (``fallback_level``) reaches its fallback within two of its
control periods and holds it through the window, no command is non-finite or outside the supply, and a killed
integrator ends in the plant's zero torque, reported. The lockstep rows of the fault matrix
(tests/faults/test_fault_matrix_ros.py) hold the exact, step-by-step checks, the recovery's timing among them.
"""

from __future__ import annotations

import functools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from zero_torque import assert_zero_torque_from

from edtsc_bringup.api.sim import execute, run_config
from edtsc_bringup.bagio.reader import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.config import load_config
from edtsc_common.faults import parse_fault
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_plant.params import load_plant_params

pytestmark = pytest.mark.ros

_ROOT = Path(tempfile.mkdtemp(prefix="edtsc-rt-faults-"))
DROPOUT = "imu.dropout@1.0:0.5"
KILL = "node.kill@1.0:integrator"
STATUS_PERIOD = 0.2  # [s] wall clock: the nodes' input statuses on /diagnostics (README, "ROS shell")
# the nodes that read the IMU, by the output that stamps their steps
READER_OUTPUTS = {"torque_observer": topics.TRACTION, "lateral_estimator": topics.LATERAL,
                  "yaw_controller": topics.YAW}


@functools.cache
def realtime_run(spec: str, duration: float) -> Path:
    config = run_config(scenario="dlc100", mode="fis", clock="realtime", duration=duration)
    out = _ROOT / spec.replace("@", "_").replace(":", "_")
    result = execute(config, engine="ros", out=out, quiet=True, faults=(parse_fault(spec),))
    assert result.complete and result.steps == round(duration / CONTROL_PERIOD)
    return result.bag


def _statuses(bag: Path) -> list[tuple[float, str, int, str, dict[str, str]]]:
    """(stamp [s], name, level, message, values) of every /diagnostics status in the bag."""
    out = []
    for stamp, array in read_messages(bag, [topics.DIAGNOSTICS.name])[topics.DIAGNOSTICS.name]:
        for status in array.status:
            level = int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)
            out.append((stamp / 1e9, status.name, level, status.message, {v.key: v.value for v in status.values}))
    return out


def _commands(bag: Path) -> np.ndarray:
    return np.array([(m.left, m.right) for _, m in read_messages(bag, [topics.VOLTAGE.name])[topics.VOLTAGE.name]])


def test_a_realtime_imu_dropout_withholds_its_window_and_the_imu_readers_report_it() -> None:
    bag = realtime_run(DROPOUT, 3.0)
    fault = parse_fault(DROPOUT)
    data = custom_data(bag)
    assert json.loads(data["edtsc.faults"]) == [DROPOUT]
    # the relay ticks on the plant's stamps: exactly the window's steps withheld, whatever the host's speed
    assert json.loads(data["edtsc.fault_lost"]) == {topics.IMU.name: round(fault.duration / CONTROL_PERIOD)}
    imu = read_messages(bag, [topics.IMU.name])[topics.IMU.name]  # the bag holds what the plant published
    assert [t for t, _ in imu] == [k * STEP_NS for k in range(600)]
    # a node's status carries the stamp of its last step, so a reader reports the dropout stamped as its last step
    # before it: on time the sample before T (as the lockstep rows: from cause_step - 1); on a host that starved the
    # chain already before T, an earlier one (seen: the lateral estimator's last step at 0.950 s)
    end = fault.start + fault.duration + STATUS_PERIOD
    statuses = _statuses(bag)
    # The integrator is checked step by step on /control/fis (the test below), not on its 0.2 s statuses: on a
    # starved host its status timer can miss the window altogether (seen once in six runs: none stamped inside)
    for node, output in READER_OUTPUTS.items():
        since = min(fault.start - CONTROL_PERIOD, _last_stamp_before(bag, output, fault.start) / 1e9)
        inside = [(level, message) for t, name, level, message, _ in statuses
                  if name == f"{node}/inputs" and since <= t <= end]
        assert any(level == 2 and "imu" in message for level, message in inside), (node, inside)
    commands = _commands(bag)
    assert np.isfinite(commands).all()
    assert (np.abs(commands) <= load_config().values_dict()["motor.supply_voltage"]).all()


def _last_stamp_before(bag: Path, topic: topics.Topic, start: float) -> int:
    """The newest stamp [ns] of ``topic`` before ``start`` [s] (-1: none): its publisher's last step on a sample
    from before the dropout."""
    limit = round(start * 1e9)
    return max((stamp for stamp, _ in read_messages(bag, [topic.name])[topic.name] if stamp < limit), default=-1)


def _window_levels(bag: Path, last_sample: int) -> list[int]:
    """The fallback levels of the integrator's steps after its step on the sample stamped ``last_sample`` [ns], its
    last before the dropout, up to its first step on a later sample (/control/fis, in publication order).

    In realtime the integrator publishes every control period: on the yaw controller's output (a synchronised
    step, stamped as its IMU sample) or, once none came for 1.5 periods, on its period timer, stamped as the newest
    sample it has (edtsc_common.core_node). So inside an IMU dropout every step is a timer step stamped
    ``last_sample``, one per period of the integrator's own clock: the n-th of them is its n-th period without
    a new sample."""
    fis = [(stamp, m.fallback_level) for stamp, m in read_messages(bag, [topics.FIS.name])[topics.FIS.name]]
    first = [stamp for stamp, _ in fis].index(last_sample)
    after = fis[first + 1:]
    end = next((i for i, (stamp, _) in enumerate(after) if stamp > last_sample), len(after))
    return [level for _, level in after[:end]]


def test_a_realtime_imu_dropout_reaches_the_fallback_within_two_periods_and_holds_it_through_the_window() -> None:
    """Issue 15's "each level reached within 2 control periods of its cause", step by step in realtime: the first
    or second period that misses the IMU sample is at level 1 (a starved host may find the driver input stale too:
    level 2, the stricter one), and no later one inside the window is back at NORMAL. Counted in the integrator's
    own periods, so that it holds on any host (a starved node misses periods of its own; README, "Realtime"; how
    many periods the window spans is the host's: the plant's steps run late on a starved one)."""
    bag = realtime_run(DROPOUT, 3.0)
    fault = parse_fault(DROPOUT)
    # on time the sample before T; on a host that starved the chain already before T, an earlier one (seen: 0.930 s,
    # the integrator at level 2 from then on)
    levels = _window_levels(bag, _last_stamp_before(bag, topics.FIS, fault.start))
    assert len(levels) >= 2, levels
    falling_back = [level in (1, 2) for level in levels]
    assert any(falling_back[:2]), levels[:4]
    # never back to NORMAL while the IMU is missing. RECOVERY (3) may appear: toward the differential action, when a
    # level-2 cause of a starved host (the driver input late) clears while the IMU's level-1 cause remains
    assert 0 not in levels[falling_back.index(True):], levels


def test_a_realtime_integrator_kill_is_reported_and_ends_in_the_plants_zero_torque() -> None:
    """The launcher SIGKILLs the integrator at T; the plant applies its last command until the inverters' command
    timeout (``plant.command_timeout`` on its ROS clock), then zero torque (V = K_b omega_m) on every step to the
    end, flagged ``plant/command_timeout`` ERROR. No command stamped from T on reaches the bag."""
    bag = realtime_run(KILL, 2.0)
    kill_step = round(parse_fault(KILL).start / CONTROL_PERIOD)
    report = json.loads(custom_data(bag)["edtsc.node_kill"])
    assert report["node"] == "integrator" and report["step"] == kill_step and report["returncode"] == -9
    statuses = _statuses(bag)
    assert any(name == "launcher/node.kill" and "integrator" in message for _, name, _, message, _ in statuses)
    assert [t for t, _ in read_messages(bag, [topics.VOLTAGE.name])[topics.VOLTAGE.name]][-1] < kill_step * STEP_NS
    values = load_config().values_dict()
    timeouts = [(level, v) for _, name, level, _, v in statuses if name == "plant/command_timeout"]
    assert timeouts and timeouts[0][0] == 2 and timeouts[-1][0] == 2
    final = timeouts[-1][1]
    # the timeout is wall time, from the newest command's arrival: on a starved host a command the integrator
    # stamped before T can still arrive after a first timeout (a WARN: commands back, then ERROR again; seen on a
    # fresh CI host), so the last episode is the one that lasts, from some step after T to the end
    first_lost, steps = int(final["first_lost_step"]), 400
    assert kill_step <= first_lost < steps
    assert int(final["last_lost_step"]) == steps - 1 and int(final["lost_commands"]) >= steps - first_lost
    timing = [m for _, m in read_messages(bag, [topics.STEP_TIMING.name])[topics.STEP_TIMING.name]]
    assert all(m.command_age < 0.0 for m in timing[first_lost:])  # every one of them on zero torque
    assert_zero_torque_from(bag, first_lost, load_plant_params(values).motor)  # physically (zero_torque.py)

"""End to end: the node graph as separate processes over real DDS, the in-process engine, and their agreement.

The bags are read back with an independent reader (``mcap`` + ``mcap-ros2-support``), not with rosbags.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_messages import fields, read_decoded

from edtsc_bringup.api.sim import execute, run_config
from edtsc_common import topics

pytestmark = pytest.mark.ros

DURATION = 1.0  # [s] sim time: 200 steps, enough to cross the launch transient
STEPS = round(DURATION / 0.005)
# wall-clock or engine-specific by construction (see edtsc_bringup.api.engine): excluded from the comparison
NOT_COMPARED = {topics.DIAGNOSTICS.name}


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sil")
    config = run_config(scenario="dlc40", mode="fis", clock="lockstep", duration=DURATION, seed=3)
    ros = execute(config, engine="ros", out=root / "ros", quiet=True)
    stack = execute(config, engine="ros", out=root / "stack", quiet=True, compose="stack")
    inprocess = execute(config, engine="inprocess", out=root / "inprocess", quiet=True)
    assert ros.steps == stack.steps == inprocess.steps == STEPS
    return {"ros": ros.bag, "stack": stack.bag, "inprocess": inprocess.bag}


def test_ros_graph_bag_holds_every_contract_topic_once_per_step(bags: dict[str, Path]) -> None:
    messages = read_decoded(bags["ros"])
    for topic in topics.CONTRACT:
        assert topic.name in messages, f"{topic.name} not recorded"
        if topic.per_step:
            stamps = [t for t, _ in messages[topic.name]]
            assert len(stamps) == STEPS, f"{topic.name}: {len(stamps)} messages for {STEPS} steps"
            assert stamps == [k * 5_000_000 for k in range(STEPS)], f"{topic.name}: stamps are not t_k = k * 5 ms"


@pytest.mark.parametrize("graph", ["ros", "stack"])  # seven processes, or the core nodes composed in one
def test_inprocess_engine_equals_the_ros_graph_in_lockstep(bags: dict[str, Path], graph: str) -> None:
    ros = read_decoded(bags[graph])
    inprocess = read_decoded(bags["inprocess"])
    for topic in topics.CONTRACT:
        if topic.name in NOT_COMPARED:
            continue
        assert len(ros[topic.name]) == len(inprocess[topic.name]), topic.name
        for (t_ros, m_ros), (t_in, m_in) in zip(ros[topic.name], inprocess[topic.name], strict=True):
            assert t_ros == t_in
            a, b = fields(m_ros), fields(m_in)
            if topic is topics.STEP_TIMING:  # wall-clock age of the command: 0 in process by construction
                a.pop("command_age"), b.pop("command_age")
            assert a == b, f"{topic.name} at {t_ros} ns differs: " + ", ".join(
                k for k in a if a[k] != b.get(k))


@pytest.fixture(scope="module")
def current_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """command.interface current (issue 14): the integrator's current set-points drive the plant."""
    root = tmp_path_factory.mktemp("sil_current")
    config = run_config(scenario="dlc40", mode="fis", clock="lockstep", duration=DURATION, seed=3,
                        overrides=["command.interface=current"])
    ros = execute(config, engine="ros", out=root / "ros", quiet=True)
    inprocess = execute(config, engine="inprocess", out=root / "inprocess", quiet=True)
    assert ros.steps == inprocess.steps == STEPS
    return {"ros": ros.bag, "inprocess": inprocess.bag}


def test_inprocess_engine_equals_the_ros_graph_on_the_current_interface(current_bags: dict[str, Path]) -> None:
    ros = read_decoded(current_bags["ros"])
    inprocess = read_decoded(current_bags["inprocess"])
    assert len(ros[topics.CURRENT.name]) == STEPS  # recorded, one set-point pair per step
    for topic in (*topics.CONTRACT, topics.CURRENT):
        if topic.name in NOT_COMPARED:
            continue
        assert len(ros[topic.name]) == len(inprocess[topic.name]), topic.name
        for (t_ros, m_ros), (t_in, m_in) in zip(ros[topic.name], inprocess[topic.name], strict=True):
            a, b = fields(m_ros), fields(m_in)
            if topic is topics.STEP_TIMING:
                a.pop("command_age"), b.pop("command_age")
            assert t_ros == t_in and a == b, f"{topic.name} at {t_ros} ns differs"


def test_lockstep_ros_graph_never_misses_a_command(bags: dict[str, Path]) -> None:
    timing = read_decoded(bags["ros"])[topics.STEP_TIMING.name]
    assert not any(m.deadline_missed for _, m in timing)
    assert all(m.command_step == m.step for _, m in timing)
    assert all(math.isfinite(m.command_age) and m.command_age >= 0 for _, m in timing)


def _raw_messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list] = defaultdict(list)
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages():
            out[channel.topic].append((message.log_time, bytes(message.data)))
    return out


def test_inprocess_runs_with_the_same_seed_are_bit_identical(tmp_path: Path) -> None:
    config = run_config(scenario="dlc40", mode="fis", duration=DURATION, seed=5)
    first = execute(config, engine="inprocess", out=tmp_path / "a", quiet=True)
    second = execute(config, engine="inprocess", out=tmp_path / "b", quiet=True)
    a, b = _raw_messages(first.bag), _raw_messages(second.bag)
    assert a.keys() == b.keys()
    for name in a:
        if name == topics.DIAGNOSTICS.name:  # serialised by rclpy, whose alignment padding is uninitialised
            decoded_a, decoded_b = read_decoded(first.bag)[name], read_decoded(second.bag)[name]
            assert [(t, fields(m)) for t, m in decoded_a] == [(t, fields(m)) for t, m in decoded_b]
        else:
            assert a[name] == b[name], f"{name}: message bytes differ between two runs with the same seed"


def test_a_different_seed_changes_the_sensor_noise(tmp_path: Path) -> None:
    first = execute(run_config(scenario="dlc40", duration=0.2, seed=5), engine="inprocess", out=tmp_path / "a",
                    quiet=True)
    second = execute(run_config(scenario="dlc40", duration=0.2, seed=6), engine="inprocess", out=tmp_path / "b",
                     quiet=True)
    a, b = _raw_messages(first.bag), _raw_messages(second.bag)
    assert a[topics.IMU.name] != b[topics.IMU.name]
    assert a[topics.GROUND_TRUTH.name][0] == b[topics.GROUND_TRUTH.name][0]  # same initial state, only noise moves

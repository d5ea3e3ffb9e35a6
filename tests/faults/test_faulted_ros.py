"""The ROS engine's fault stage (the fault relay, edtsc_common.fault_wire) against the in-process engine's: the
same seven wire faults at once on a short dlc100 fis lockstep run give the same bag, message for message and field
for field, on every per-step topic (the gaps in the estimates included), and the same lost counts in the metadata.

The bags are read with an independent reader (mcap + mcap-ros2-support), as in tests/bringup/test_sil_run.py.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_messages import fields, read_decoded

from edtsc_bringup.api.sim import execute, run_config
from edtsc_bringup.bagio.reader import custom_data
from edtsc_common import topics
from edtsc_common.faults import parse_fault

pytestmark = pytest.mark.ros

DURATION = 1.5  # [s] 300 steps
STEPS = round(DURATION / 0.005)
# every wire fault, in windows that overlap in places (a stuck wheel under a random wheel loss, a delayed feedback
# beside an IMU dropout's end), each inside the run
FAULTS = ("imu.dropout@0.5:0.2", "wheels.loss@0.3:0.4:0.3", "feedback.delay@0.65:0.2:10", "driver.burst_loss@1.1:5",
          "imu.nan@1.25:0.05", "imu.bias@1.3", "wheels.stuck@0.2:1.0:1")
# /diagnostics: the nodes' watchdog statuses go out on a wall-clock timer in the ROS graph, on a change in process;
# /sim/step_timing's command_age is wall-clock time (0 in process): compared without it
NOT_COMPARED = {topics.DIAGNOSTICS.name}


def _read(bag: Path) -> dict[str, list]:
    return {topic: [(time, fields(msg)) for time, msg in messages] for topic, messages in read_decoded(bag).items()}


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("faulted")
    config = run_config(scenario="dlc100", mode="fis", clock="lockstep", duration=DURATION, seed=1)
    faults = tuple(parse_fault(spec) for spec in FAULTS)
    ros = execute(config, engine="ros", out=root / "ros", quiet=True, faults=faults)
    inprocess = execute(config, engine="inprocess", out=root / "inprocess", quiet=True, faults=faults)
    assert ros.steps == inprocess.steps == STEPS
    assert ros.complete and inprocess.complete
    return {"ros": ros.bag, "inprocess": inprocess.bag}


def test_the_faulted_ros_graph_equals_the_inprocess_engine_in_lockstep(bags: dict[str, Path]) -> None:
    ros, inprocess = _read(bags["ros"]), _read(bags["inprocess"])
    assert set(ros) == set(inprocess)
    gaps = 0
    for topic in topics.CONTRACT:
        if topic.name in NOT_COMPARED:
            continue
        a, b = ros[topic.name], inprocess[topic.name]
        assert [t for t, _ in a] == [t for t, _ in b], f"{topic.name}: different steps recorded"
        if topic is topics.STEP_TIMING:
            a = [(t, {k: v for k, v in f.items() if k != "command_age"}) for t, f in a]
            b = [(t, {k: v for k, v in f.items() if k != "command_age"}) for t, f in b]
        assert a == b, f"{topic.name}: messages differ"
        gaps += STEPS - len(a)
    assert gaps > 0  # the faults did silence the estimators in places: the gaps were compared too


def test_the_metadata_records_the_faults_and_the_same_losses(bags: dict[str, Path]) -> None:
    ros, inprocess = custom_data(bags["ros"]), custom_data(bags["inprocess"])
    assert json.loads(ros["edtsc.faults"]) == list(FAULTS)
    lost = json.loads(ros["edtsc.fault_lost"])
    assert lost == json.loads(inprocess["edtsc.fault_lost"])
    assert lost["/imu/data"] >= 40 and lost["/driver/input"] == 5  # the dropout's 40 steps (and NaN: none lost)


def _raw(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages():
            out[channel.topic].append((message.log_time, message.data))
    return out


@pytest.mark.long
def test_a_faulted_lockstep_ros_run_reproduces_bit_for_bit(bags: dict[str, Path], tmp_path: Path) -> None:
    config = run_config(scenario="dlc100", mode="fis", clock="lockstep", duration=DURATION, seed=1)
    again = execute(config, engine="ros", out=tmp_path / "again", quiet=True,
                    faults=tuple(parse_fault(spec) for spec in FAULTS))
    first, second = _raw(bags["ros"]), _raw(again.bag)
    for topic in topics.CONTRACT:
        if topic.name in NOT_COMPARED or topic is topics.STEP_TIMING:  # command_age: wall clock
            continue
        assert first[topic.name] == second[topic.name], topic.name

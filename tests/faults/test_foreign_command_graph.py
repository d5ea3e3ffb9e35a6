"""``foreign.command@T:D`` through the ROS engine's launcher (issue 15): the seven-process lockstep graph plus the
foreign publisher as a ninth process (edtsc_bringup.foreign_publisher) on /motors/voltage_command.

Asserted on a short dlc100 fis run against the in-process engine (the same fault, and no fault): every foreign
command of the window is rejected and counted (D / dt of them: lossless QoS, the count is exact), the plant's
ground truth equals both in-process runs' on every step (whatever order the two commands of a step arrived in),
the bag holds both publishers' commands (the recorder keeps a second publisher's message of the same stamp), and
/diagnostics carries the plant's ``plant/command_integrity`` ERROR naming the count and the foreign publisher's own
count. Messages are compared decoded (mcap + mcap-ros2-support, an independent reader), as in
tests/bringup/test_sil_run.py.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from edtsc_bringup.api.sim import execute, run_config
from edtsc_common import topics
from edtsc_common.command_token import derived_token
from edtsc_common.faults import parse_fault

pytestmark = [pytest.mark.ros, pytest.mark.long]  # one lockstep graph run of 3 s plus start-up: ~40-60 s here

DURATION = 3.0  # [s] 600 steps
STEPS = round(DURATION / 0.005)
SPEC = "foreign.command@2:0.5"
WINDOW = range(400, 500)  # [steps] [T, T + D) / dt: 100 foreign commands
# /diagnostics differs between the engines by design (wall-clock timers in the graph); step_timing's command_age is
# wall-clock time in the graph (0 in process)
NOT_COMPARED = {topics.DIAGNOSTICS.name, topics.STEP_TIMING.name}


def _read(bag: Path) -> dict[str, list]:
    out: dict[str, list] = defaultdict(list)
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            out[channel.topic].append((message.log_time, decoded))
    return out


def _fields(msg) -> tuple:
    """A message's fields, nested messages and arrays flattened, as a hashable tuple (repr keeps -0.0 and nan)."""
    return tuple((name, _fields(value) if hasattr(value, "__slots__") else repr(value))
                 for name in msg.__slots__ for value in (getattr(msg, name),))


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, list]]:
    root = tmp_path_factory.mktemp("foreign_graph")
    config = run_config(scenario="dlc100", mode="fis", clock="lockstep", duration=DURATION, seed=1)
    faults = (parse_fault(SPEC),)
    out = {}
    for name, engine, fault in (("ros", "ros", faults), ("inprocess", "inprocess", faults),
                                ("nominal", "inprocess", ())):
        result = execute(config, engine=engine, out=root / name, quiet=True, faults=fault)
        assert result.complete and result.steps == STEPS, name
        out[name] = _read(result.bag)
    return out


def _statuses(bag: dict[str, list], name: str) -> list:
    return [status for _t, array in bag[topics.DIAGNOSTICS.name] for status in array.status if status.name == name]


def test_every_foreign_command_is_rejected_and_counted(bags: dict[str, dict[str, list]]) -> None:
    ros = bags["ros"]
    integrity = _statuses(ros, "plant/command_integrity")
    assert integrity and all(status.level == 2 for status in integrity)  # ERROR
    final = {v.key: v.value for v in integrity[-1].values}
    assert final["rejected_commands"] == str(len(WINDOW))
    assert integrity[-1].message.startswith(f"{len(WINDOW)} command(s) on /motors/voltage_command without")
    assert {v.key: v.value for v in _statuses(ros, "plant")[-1].values}["foreign_commands"] == str(len(WINDOW))
    foreign = _statuses(ros, "foreign_publisher")  # the publisher's own count, recorded
    assert [{v.key: v.value for v in s.values}["published"] for s in foreign] == [str(len(WINDOW))]


def test_the_ground_truth_equals_the_inprocess_runs_on_every_step(bags: dict[str, dict[str, list]]) -> None:
    truth = {name: [(t, _fields(m)) for t, m in bag[topics.GROUND_TRUTH.name]] for name, bag in bags.items()}
    assert len(truth["ros"]) == STEPS
    assert truth["ros"] == truth["inprocess"]
    assert truth["ros"] == truth["nominal"]


def test_the_bag_holds_both_publishers_commands(bags: dict[str, dict[str, list]]) -> None:
    token = derived_token("dlc100", "fis", 1)  # the integrator's (run.command_token -1: derived)
    commands = bags["ros"][topics.VOLTAGE.name]
    assert len(commands) == STEPS + len(WINDOW)
    ours = [(t, _fields(m)) for t, m in commands if m.run_token == token]
    foreign = [t for t, m in commands if m.run_token == 0]
    assert len(ours) + len(foreign) == len(commands)
    assert foreign == [k * 5_000_000 for k in WINDOW]  # one per step of the window, stamped as that step
    # the integrator's commands: one per step, equal to the fault-free in-process run's (the car was unaffected)
    assert ours == [(t, _fields(m)) for t, m in bags["nominal"][topics.VOLTAGE.name]]


def test_the_faulted_graph_equals_the_faulted_inprocess_engine(bags: dict[str, dict[str, list]]) -> None:
    ros, inprocess = bags["ros"], bags["inprocess"]
    assert set(ros) == set(inprocess)
    for topic in topics.CONTRACT:
        if topic.name in NOT_COMPARED:
            continue
        a = Counter((t, _fields(m)) for t, m in ros[topic.name])  # the two commands of a step: either order
        b = Counter((t, _fields(m)) for t, m in inprocess[topic.name])
        assert a == b, topic.name

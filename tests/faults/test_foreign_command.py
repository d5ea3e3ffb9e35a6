"""``foreign.command@T:D`` in process (issue 15): a second publisher's token-less commands reach the plant before
the integrator's in every step of the window; the plant rejects and counts them and the car is unaffected."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader

from edtsc_bringup.api.engine import run_inprocess
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.command_token import run_token
from edtsc_common.faults import parse_fault

DURATION = 1.5  # [s] 300 steps
SPEC = "foreign.command@0.5:0.5"  # steps 100..199
WINDOW = range(100, 200)


def _raw(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Per topic, (log time, CDR bytes) of every message, read with the mcap library (not the project's reader)."""
    out: dict[str, list] = defaultdict(list)
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages():
            out[channel.topic].append((message.log_time, message.data))
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("foreign")
    out = {}
    for name, token, faults in (("nominal", None, ()), ("foreign", None, (SPEC,)), ("unchecked", 0, (SPEC,))):
        overrides = [] if token is None else [f"run.command_token={token}"]
        config = run_config(scenario="dlc100", mode="fis", duration=DURATION, overrides=overrides)
        result = run_inprocess(config, out=root / name, faults=tuple(parse_fault(f) for f in faults))
        assert result.complete and result.steps == round(DURATION / 0.005)
        out[name] = result.bag
    return out


def test_the_car_is_unaffected_by_a_foreign_publisher(bags: dict[str, Path]) -> None:
    nominal, foreign = _raw(bags["nominal"]), _raw(bags["foreign"])
    for topic in topics.CONTRACT:  # every message of every other topic byte for byte, ground truth included
        if topic not in (topics.VOLTAGE, topics.DIAGNOSTICS):
            assert foreign[topic.name] == nominal[topic.name], topic.name
    # the command topic holds the integrator's commands unchanged, plus one foreign message per step of the window
    commands = foreign[topics.VOLTAGE.name]
    integrator = [m for m in commands if m in set(nominal[topics.VOLTAGE.name])]
    assert integrator == nominal[topics.VOLTAGE.name]
    extra = [t for t, data in commands if (t, data) not in set(integrator)]
    assert extra == [k * 5_000_000 for k in WINDOW]


def test_every_foreign_command_is_rejected_counted_and_reported(bags: dict[str, Path]) -> None:
    config = run_config(scenario="dlc100", mode="fis", duration=DURATION)
    token = run_token(config.values_dict())
    messages = read_messages(bags["foreign"], [topics.VOLTAGE.name, topics.DIAGNOSTICS.name])
    tokens = [m.run_token for _t, m in messages[topics.VOLTAGE.name]]
    assert tokens.count(0) == len(WINDOW) and tokens.count(token) == 300  # the foreign ones carry none
    integrity = [(t, s) for t, d in messages[topics.DIAGNOSTICS.name] for s in d.status
                 if s.name == "plant/command_integrity"]
    assert [t for t, _ in integrity] == [500_000_000, 1_000_000_000, 1_500_000_000]  # first, once a second, end
    assert all(s.level == 2 for _t, s in integrity)
    assert integrity[-1][1].message.startswith(f"{len(WINDOW)} command(s) on /motors/voltage_command without")
    assert {v.key: v.value for v in integrity[-1][1].values}["rejected_commands"] == str(len(WINDOW))
    published = json.loads(custom_data(bags["foreign"])["edtsc.published"])
    assert published[topics.VOLTAGE.name] == {"foreign": len(WINDOW), "integrator": 300}


def test_without_the_token_check_the_foreign_publisher_moves_the_car(bags: dict[str, Path]) -> None:
    nominal, unchecked = _raw(bags["nominal"]), _raw(bags["unchecked"])
    truth = topics.GROUND_TRUTH.name
    assert unchecked[truth][:101] == nominal[truth][:101]  # up to the first foreign command's effect
    assert unchecked[truth][101] != nominal[truth][101]
    messages = read_messages(bags["unchecked"], [truth])[truth]
    assert max(abs(m.motor_current[0]) for _t, m in messages) > 300.0  # [A] 0 V at 100 km/h: braking at the limit

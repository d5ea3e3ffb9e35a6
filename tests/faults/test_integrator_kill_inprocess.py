"""``node.kill@T:integrator`` in the in-process engine (issue 15): the integrator's core is not called from T on (what
the ROS graph's relay makes of the SIGKILL), and the plant's inverters' command timeout (edtsc_plant.command_timeout)
runs every step from round(T / dt) on the safe command, zero torque, counted and flagged; the run goes on to its
end. The ROS engine's run of the same fault equals this one command for command (tests/faults/
test_fault_matrix_ros.py, long)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from edtsc_bringup.api.fault_matrix import recorded_counts
from edtsc_bringup.api.sim import execute, run_config
from edtsc_bringup.bagio.reader import custom_data, read_messages
from edtsc_common import topics
from edtsc_common.faults import parse_fault
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_plant.params import load_plant_params

DURATION = 1.5  # [s]
SPEC = "node.kill@0.5:integrator"
KILL_STEP = round(0.5 / CONTROL_PERIOD)
STEPS = round(DURATION / CONTROL_PERIOD)


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("integrator-kill")
    config = run_config(scenario="dlc100", mode="fis", clock="lockstep", duration=DURATION, seed=1)
    killed = execute(config, engine="inprocess", out=root / "killed", quiet=True, faults=(parse_fault(SPEC),))
    clean = execute(config, engine="inprocess", out=root / "clean", quiet=True)
    assert killed.steps == clean.steps == STEPS and killed.complete
    return {"killed": killed.bag, "clean": clean.bag}


def test_the_commands_end_at_the_kill_and_the_rest_of_the_graph_goes_on(bags: dict[str, Path]) -> None:
    messages = read_messages(bags["killed"])
    for topic in (topics.VOLTAGE, topics.FIS):
        assert [t for t, _ in messages[topic.name]] == [k * STEP_NS for k in range(KILL_STEP)], topic.name
    for topic in (topics.TRACTION, topics.LATERAL, topics.YAW, topics.SLIP, topics.GROUND_TRUTH):
        assert len(messages[topic.name]) == STEPS, topic.name
    lost = json.loads(custom_data(bags["killed"])["edtsc.fault_lost"])
    assert lost == {topics.FIS.name: STEPS - KILL_STEP, topics.VOLTAGE.name: STEPS - KILL_STEP}
    published = json.loads(custom_data(bags["killed"])["edtsc.published"])
    assert published[topics.VOLTAGE.name] == {"integrator": KILL_STEP}
    counts = recorded_counts(bags["killed"])
    assert {t: sum(p.values()) for t, p in published.items()} == counts  # every published message in the bag


def test_before_the_kill_the_car_is_the_fault_free_one(bags: dict[str, Path]) -> None:
    killed, clean = (read_messages(bags[name], [topics.GROUND_TRUTH.name], raw=True)[topics.GROUND_TRUTH.name]
                     for name in ("killed", "clean"))
    assert [bytes(r) for _, r in killed[:KILL_STEP + 1]] == [bytes(r) for _, r in clean[:KILL_STEP + 1]]
    assert bytes(killed[KILL_STEP + 1][1]) != bytes(clean[KILL_STEP + 1][1])  # the safe command acted from k_T


def test_every_step_from_the_kill_on_runs_on_zero_torque_and_is_flagged(bags: dict[str, Path]) -> None:
    messages = read_messages(bags["killed"], [topics.STEP_TIMING.name, topics.GROUND_TRUTH.name,
                                              topics.DIAGNOSTICS.name])
    missed = [m.deadline_missed for _, m in messages[topics.STEP_TIMING.name]]
    assert missed == [False] * KILL_STEP + [True] * (STEPS - KILL_STEP)
    statuses = [(t // STEP_NS, s) for t, array in messages[topics.DIAGNOSTICS.name] for s in array.status
                if s.name == "plant/command_timeout"]
    assert statuses[0][0] == KILL_STEP and all(int.from_bytes(s.level, "little") == 2 if isinstance(s.level, bytes)
                                                 else s.level == 2 for _, s in statuses)
    assert topics.VOLTAGE.name in statuses[0][1].message
    assert {v.key: v.value for v in statuses[-1][1].values}["lost_commands"] == str(STEPS - KILL_STEP)
    # zero torque, not 0 V: 5 L/R after the kill the current is within the hold's error K_b |d omega_m| / R
    motor = load_plant_params(run_config(scenario="dlc100").values_dict()).motor
    truth = [m for _, m in messages[topics.GROUND_TRUTH.name]]
    omega_m = np.array([t.motor_speed for t in truth])
    current = np.abs(np.array([t.motor_current for t in truth]))
    settle = KILL_STEP + int(np.ceil(5 * motor.inductance / motor.resistance / CONTROL_PERIOD))
    bound = motor.back_emf_mechanical * np.abs(np.diff(omega_m[settle - 1:], axis=0)).max() / motor.resistance
    assert current[settle:].max() <= bound < 0.05 * motor.max_current

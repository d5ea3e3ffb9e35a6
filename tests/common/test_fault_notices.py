"""The lockstep fault notices (edtsc_common.fault_wire) and the exact synchroniser's rule for them
(StampSynchronizer.withhold): a step resolves once every input arrived or was withheld; the tolerant node gets None
for the withheld input, the others skip the step; a previous-step input comes from one period back (None if
withheld), as the in-process engine's faulted loop (api/faulted.py) hands its cores."""

from __future__ import annotations

import pytest

from edtsc_common import topics as T
from edtsc_common.fault_wire import decode_notice, encode_notice, relay_plan, unpublished_closure
from edtsc_common.faults import parse_fault
from edtsc_common.stamp_sync import StampSynchronizer

P = 5_000_000  # [ns] one control period


def test_a_withheld_imu_silences_every_estimate_and_control_but_not_the_integrator() -> None:
    # by hand from the node table (docs/ARCHITECTURE.md): both estimators and the yaw controller read the IMU, the
    # yaw and slip controllers read the traction estimate; the integrator publishes every period
    assert unpublished_closure([T.IMU.name]) == {T.IMU.name, T.TRACTION.name, T.LATERAL.name, T.YAW.name,
                                                 T.SLIP.name}
    # the lateral estimate feeds the yaw controller only (the torque observer takes it from the previous step)
    assert unpublished_closure([T.LATERAL.name]) == {T.LATERAL.name, T.YAW.name}
    assert unpublished_closure([T.SLIP.name]) == {T.SLIP.name}
    for name in (T.DRIVER.name, T.WHEELS.name, T.MOTOR_FEEDBACK.name):
        closure = unpublished_closure([name])
        assert T.VOLTAGE.name not in closure and T.FIS.name not in closure
        assert T.TRACTION.name in closure and T.LATERAL.name in closure


def test_a_notice_round_trips() -> None:
    stamp, names = decode_notice(encode_notice(123 * P, {T.YAW.name, T.IMU.name}))
    assert stamp == 123 * P and names == {T.YAW.name, T.IMU.name}
    with pytest.raises(ValueError):
        decode_notice("not-a-stamp /imu/data")


def test_the_relay_plan_remaps_the_faulted_publishers_and_the_killed_node() -> None:
    plan = relay_plan([parse_fault("imu.dropout@1:1"), parse_fault("node.kill@2.5:lateral_estimator")], 0.005)
    assert plan.plant_topics == (T.IMU.name,)
    assert plan.killed == "lateral_estimator" and plan.kill_step == 500
    assert plan.remaps("plant") == plan.remaps("recorder") == (T.IMU.name,)
    assert plan.remaps("lateral_estimator") == (T.LATERAL.name,)
    assert plan.remaps("yaw_controller") == ()
    with pytest.raises(ValueError, match="one per run"):
        relay_plan([parse_fault("node.kill@1:yaw_controller"), parse_fault("node.kill@2:slip_controller")], 0.005)


def _sync(tolerant: bool, previous=()) -> StampSynchronizer:
    return StampSynchronizer(["a", "b"], previous, period_ns=P, tolerant=tolerant)


def test_the_tolerant_node_steps_with_none_for_a_withheld_input_in_either_order() -> None:
    for order in ("notice first", "message first"):
        sync = _sync(tolerant=True)
        first = sync.withhold("b", 0) if order == "notice first" else sync.add("a", 0, 1.0)
        second = sync.add("a", 0, 1.0) if order == "notice first" else sync.withhold("b", 0)
        assert first == []
        assert len(second) == 1 and second[0].stamp == 0 and second[0].values == {"a": 1.0, "b": None}


def test_any_other_node_skips_a_step_with_a_withheld_input_and_goes_on() -> None:
    sync = _sync(tolerant=False)
    assert sync.add("a", 0, 1.0) == [] and sync.withhold("b", 0) == []
    assert sync.dropped_steps == 1
    assert sync.add("a", P, 2.0) == []
    steps = sync.add("b", P, 3.0)
    assert [(s.stamp, s.values) for s in steps] == [(P, {"a": 2.0, "b": 3.0})]


def test_a_previous_step_input_is_the_one_a_period_back_and_none_when_withheld() -> None:
    sync = _sync(tolerant=False, previous=["p"])
    assert [s.values["p"] for s in sync.add("a", 0, 0.0) + sync.add("b", 0, 0.0)] == [None]  # first step
    sync.add("p", 0, "p0")
    # step 1 skipped (b withheld), its p withheld too: step 2 gets None, not p0 (the in-process rule)
    sync.add("a", P, 1.0)
    sync.withhold("b", P)
    sync.withhold("p", P)
    sync.add("a", 2 * P, 2.0)
    steps = sync.add("b", 2 * P, 2.0)
    assert [(s.stamp, s.values["p"]) for s in steps] == [(2 * P, None)]
    # step 3 waits for p of step 2, then takes it
    sync.add("a", 3 * P, 3.0)
    assert sync.add("b", 3 * P, 3.0) == []
    steps = sync.add("p", 2 * P, "p2")
    assert [(s.stamp, s.values["p"]) for s in steps] == [(3 * P, "p2")]


def test_notices_need_the_exact_policy() -> None:
    with pytest.raises(ValueError):
        StampSynchronizer(["a"], policy="latest", period_ns=P)
    with pytest.raises(RuntimeError):
        StampSynchronizer(["a"]).withhold("a", 0)

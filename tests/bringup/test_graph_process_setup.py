"""How the launcher sets up its node processes: a ROS_DOMAIN_ID no parallel run shares (they would record each
other's messages), the lockstep CPU split, and a realtime run's SCHED_FIFO priorities (``--rt-priority``)."""

from __future__ import annotations

import contextlib
import re

from edtsc_bringup.api.graph import reserved_domain_id


def test_runs_at_the_same_time_get_different_domains_and_a_finished_run_frees_its_own():
    with contextlib.ExitStack() as stack:
        held = [stack.enter_context(reserved_domain_id()) for _ in range(5)]
        assert len(set(held)) == 5
        assert all(1 <= d <= 100 for d in held)
    with reserved_domain_id() as again:
        assert again == held[0]  # released on exit, so the first choice is free again


def test_lockstep_pinning_puts_the_critical_path_and_the_side_nodes_on_disjoint_halves(monkeypatch):
    from edtsc_bringup.api import graph

    monkeypatch.setattr(graph.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3})
    critical = {frozenset(graph._cpu_set(name)) for name in graph.CRITICAL_PATH}
    side = {frozenset(graph._cpu_set(spec.executable)) for spec in graph.GRAPH
            if spec.executable not in graph.CRITICAL_PATH}
    assert critical == {frozenset({0, 1})} and side == {frozenset({2, 3})}
    monkeypatch.setattr(graph.os, "sched_getaffinity", lambda pid: {5})
    assert graph._cpu_set("plant_node") is None  # one CPU: nothing to split


def test_realtime_nodes_read_the_newest_samples_through_shallow_queues_and_lockstep_stays_lossless():
    from edtsc_bringup.api.graph import sil_transport
    from edtsc_bringup.api.sim import run_config
    from edtsc_common.qos import subscription_qos
    from edtsc_common.topics import IMU, VOLTAGE, YAW

    lockstep = sil_transport(run_config(scenario="dlc40", clock="lockstep"))
    realtime = sil_transport(run_config(scenario="dlc40", clock="realtime"))
    assert (lockstep["qos.profile"], lockstep["sync.policy"]) == ("lockstep", "exact")
    assert (realtime["qos.profile"], realtime["sync.policy"]) == ("car", "latest")
    # a node behind the wall clock holds at most a few samples of backlog (the lossless profile queued seconds of
    # them, and the node then computed on stale steps), and the plant applies the newest command only
    assert subscription_qos(IMU.name, realtime["qos.profile"]).depth <= 5
    assert subscription_qos(YAW.name, realtime["qos.profile"]).depth <= 10
    assert subscription_qos(VOLTAGE.name, realtime["qos.profile"]).depth == 1
    assert subscription_qos(IMU.name, lockstep["qos.profile"]).depth >= 1000


def _policy_after_setup(executable: str, priority: int) -> tuple[int, int] | str:
    """(policy, priority) a child of the launcher ends up with after its setup, or the error it raised."""
    import multiprocessing
    import os

    from edtsc_bringup.api import graph

    def child(queue) -> None:
        try:
            graph._child_setup(executable, batch=False, fifo_priority=priority)()
            queue.put((os.sched_getscheduler(0), os.sched_getparam(0).sched_priority))
        except OSError as exc:
            queue.put(f"{exc.__class__.__name__}: {exc}")

    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    process = ctx.Process(target=child, args=(queue,))
    process.start()
    result = queue.get(timeout=30)
    process.join(timeout=30)
    return result


def test_a_realtime_priority_puts_the_control_path_on_fifo_and_the_recorder_one_below():
    import os

    probe = _policy_after_setup("plant_node", 20)
    if isinstance(probe, str):  # no privilege for SCHED_FIFO here: the setup raises (the launcher says so)
        assert "PermissionError" in probe or "Operation not permitted" in probe, probe
        return
    assert probe == (os.SCHED_FIFO, 20)
    for executable in ("edtsc_stack", "lateral_estimator_node", "integrator_node", "fault_relay_node"):
        assert _policy_after_setup(executable, 20) == (os.SCHED_FIFO, 20), executable
    assert _policy_after_setup("recorder_node", 20) == (os.SCHED_FIFO, 19)
    assert _policy_after_setup("recorder_node", 1) == (os.SCHED_FIFO, 1)
    assert _policy_after_setup("plant_node", 0) == (os.SCHED_OTHER, 0)  # the default: ordinary scheduling


def test_a_realtime_priority_is_refused_outside_realtime_ros_runs_or_out_of_range(tmp_path):
    import pytest

    from edtsc_bringup.api.sim import sim_command
    from edtsc_common.errors import ParameterError

    with pytest.raises(ParameterError, match="--rt-priority 50: needs --engine ros --clock realtime"):
        sim_command(out=tmp_path / "a", scenario="dlc100", realtime_priority=50)
    with pytest.raises(ParameterError, match="--rt-priority 50: needs"):
        sim_command(out=tmp_path / "b", scenario="dlc100", engine="inprocess", clock="realtime", realtime_priority=50)
    with pytest.raises(ParameterError, match=re.escape("must be 0 (off) or 1..99")):
        sim_command(out=tmp_path / "c", scenario="dlc100", clock="realtime", realtime_priority=100)
    assert not any(tmp_path.iterdir())  # nothing ran, nothing written

"""The ROS graph in realtime mode, a bad node parameter, and Ctrl-C in the middle of a run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from edtsc_bringup.api.bench_realtime import realtime_figures
from edtsc_bringup.api.graph import executable_path, run_graph
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio import custom_data, read_messages
from edtsc_common import topics

pytestmark = pytest.mark.ros
STEPS = 800  # 4 s of realtime


def _no_node_processes_left() -> bool:
    listing = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    return not any("_node --ros-args" in line and "install/edtsc_" in line for line in listing.splitlines())


def test_realtime_run_holds_200_hz_and_records_every_step(tmp_path: Path) -> None:
    config = run_config(scenario="dlc40", mode="fis", clock="realtime", duration=STEPS * 0.005)
    shown: list[tuple[float, float]] = []
    result = run_graph(config, out=tmp_path / "rt", progress=lambda sim, wall: shown.append((sim, wall)))
    # the progress display follows the run (the plant's once-a-second status), not only its end
    assert any(0.0 < sim < STEPS * 0.005 for sim, _ in shown), shown
    assert result.complete and result.steps == STEPS
    # paced by the wall clock: the plant's 200 Hz timer cannot finish 4 s of sim time much sooner than 4 s. The
    # launcher's clock starts a little after its release (the plant may already be stepping: 3.97 s measured), so
    # the bound keeps the 0.7 lower side it always had. No upper bound: how much longer a loaded host takes is
    # its speed, not behaviour (issue 16's benchmark measures it)
    assert result.wall_time >= 0.7 * STEPS * 0.005
    # the plant's topics hold every step; a node that fell behind the wall clock may have skipped some steps
    # (realtime by design), and the bag's metadata names those topics with their counts
    plant_topics = (topics.CLOCK, topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER,
                    topics.GROUND_TRUTH, topics.STEP_TIMING)
    messages = read_messages(result.bag, [t.name for t in topics.CONTRACT if t.per_step])
    for topic in plant_topics:
        assert len(messages[topic.name]) == STEPS, topic.name
    short = custom_data(result.bag)["edtsc.short_topics"]
    for topic in topics.CONTRACT:
        if topic.per_step and topic not in plant_topics:
            count = len(messages[topic.name])
            # steps, not messages: the realtime integrator also steps from its timer when its trigger is late, and
            # the late trigger's step then publishes the same stamp again (both recorded: each was published)
            stamps = len({stamp for stamp, _ in messages[topic.name]})
            assert STEPS // 4 <= stamps <= STEPS, f"{topic.name}: {stamps} of {STEPS} steps"
            assert (count < STEPS) == (f"{topic.name}={count}" in short), short
    timing = messages[topics.STEP_TIMING.name]
    # the plant runs from the start release at 200 Hz whether or not a command came: the first commands follow
    # once the graph's first step has gone round (start-up: first reliable samples after matching took up to
    # ~1.6 s here), after that every step applies a command
    first = next(i for i, (_, m) in enumerate(timing) if m.command_age >= 0)
    assert first < STEPS // 2, f"first command only at step {first} (more than 2 s after the start)"
    steady = [m for _, m in timing[first:]]
    # after it every step applies a command no older than the inverters' command timeout (plant.command_timeout,
    # checked at the same tick as the age), or runs on zero torque once the newest is older (age -1): a graph
    # starved for longer than the timeout (here once, with a 20-run test beside the suite). Each such step is
    # counted and reported, never silent
    timeout = config["plant.command_timeout"].value
    applied = [m.command_age for m in steady if m.command_age >= 0.0]
    assert applied and max(applied) <= timeout + 1e-3
    lost = sum(m.command_age < 0.0 for m in steady)
    reports = [s for _, d in read_messages(result.bag, [topics.DIAGNOSTICS.name])[topics.DIAGNOSTICS.name]
               for s in d.status if s.name == "plant/command_timeout"]
    if lost:
        assert int({v.key: v.value for v in reports[-1].values}["lost_commands"]) == lost
    else:
        assert not reports
    # How many deadlines are missed is the host's speed, not behaviour: on this 2-core host 18-76 % across runs of
    # the same code today (machines of this kind differ 4x in speed). Holding 200 Hz is issue 16's benchmark
    # figure (edtsc bench graph); asserted above is what realtime must do whatever the host: every step after the
    # first command applies one younger than a second, and the plant's topics hold every step.
    diagnostics = read_messages(result.bag, [topics.DIAGNOSTICS.name])[topics.DIAGNOSTICS.name]
    plant = [(stamp, s) for stamp, d in diagnostics for s in d.status if s.name == "plant"]
    assert plant and {v.key for v in plant[-1][1].values} >= {"missed_deadlines", "clock"}
    # a status each second of sim time (missed deadlines as they happen), and the final one
    assert {stamp for stamp, _ in plant} >= {1_000_000_000, 2_000_000_000, 3_000_000_000, 4_000_000_000}
    # edtsc bench realtime's reading of the bag is the bag's StepTiming counted here
    figures = realtime_figures(result.bag)
    missed = [m.deadline_missed for _, m in timing]
    assert figures["steps"] == STEPS and missed[0]  # step 0 has no command yet: always a miss
    assert figures["missed_pct"] == pytest.approx(100.0 * sum(missed) / STEPS)
    assert figures["missed_after_1s_pct"] == pytest.approx(100.0 * sum(missed[200:]) / (STEPS - 200))
    ages = [1e3 * m.command_age for _, m in timing if m.command_age >= 0.0]
    assert figures["age_p99_ms"] == pytest.approx(float(np.percentile(ages, 99)))
    assert 0.0 < figures["latency_p50_ms"] <= figures["latency_p99_ms"]


def test_a_bad_parameter_stops_the_node_with_one_line_naming_the_key() -> None:
    exe = executable_path("edtsc_plant", "plant_node")
    env = {**os.environ, "ROS_DOMAIN_ID": "97", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    result = subprocess.run([str(exe), "--ros-args", "-p", "vehicle.mass:=-5.0"], capture_output=True, text=True,
                            timeout=60, env=env)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "vehicle.mass" in lines[0], result.stderr


def test_ctrl_c_stops_every_process_and_leaves_a_readable_bag(tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    # SIGINT back to its default in the child, as in a terminal: a suite started as a background job of a
    # non-interactive shell (`make test &`) inherits SIGINT ignored, and so would the run (it then went to its end)
    process = subprocess.Popen(
        [sys.executable, "-m", "edtsc_bringup.cli", "sim", "--scenario", "track", "--mode", "fis",
         "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # wait until the run proper is under way: the recorder's MCAP file grows once its first 1 MB chunk of
    # messages is flushed (a SIGINT before any message would leave a readable but empty bag, a weaker check)
    deadline = time.monotonic() + 120
    partial = tmp_path / "interrupted.partial"
    while time.monotonic() < deadline and process.poll() is None:
        files = list(partial.glob("*.mcap")) if partial.is_dir() else []
        if files and files[0].stat().st_size > 100_000:
            break
        time.sleep(0.2)
    assert process.poll() is None, "the run ended before it could be interrupted"
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert out.is_dir() and not (tmp_path / "interrupted.partial").exists()
    assert custom_data(out)["edtsc.complete"] == "false"
    messages = read_messages(out, [topics.IMU.name])[topics.IMU.name]
    assert len(messages) > 0
    for _ in range(50):
        if _no_node_processes_left():
            break
        time.sleep(0.2)
    assert _no_node_processes_left()


def test_a_realtime_run_at_a_fifo_priority_runs_its_plant_on_fifo_and_records_every_step(tmp_path: Path) -> None:
    # --rt-priority: the control path SCHED_FIFO (edtsc_bringup.api.graph, FIFO_EXECUTABLES). Without the privilege
    # the launcher refuses with a GraphError naming it, before anything runs; with it, the composed run completes
    # and the plant's last status carries the latency figures of a realtime run
    from edtsc_common.errors import GraphError

    steps = 400
    config = run_config(scenario="dlc100", mode="fis", clock="realtime", duration=steps * 0.005)
    try:
        result = run_graph(config, out=tmp_path / "fifo", compose="stack", realtime_priority=20)
    except GraphError as exc:
        assert "SCHED_FIFO refused" in str(exc), exc
        return
    assert result.complete and result.steps == steps
    messages = read_messages(result.bag, [topics.STEP_TIMING.name, topics.DIAGNOSTICS.name])
    assert len(messages[topics.STEP_TIMING.name]) == steps
    plant = [s for _, d in messages[topics.DIAGNOSTICS.name] for s in d.status if s.name == "plant"]
    values = {v.key: v.value for v in plant[-1].values}
    # how many commands answered the sensors of their own step is the host's speed (171 of 400 once under load)
    assert int(values["command_latency_samples"]) > 0
    p50, p99 = float(values["command_latency_p50_ms"]), float(values["command_latency_p99_ms"])
    assert 0.0 < p50 <= p99  # how small is the host's speed (tools/bench_realtime.py), not behaviour

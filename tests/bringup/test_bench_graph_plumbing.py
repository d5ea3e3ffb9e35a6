"""The graph benchmark's plumbing: per-process CPU accounting and the bare DDS chain's topology (no timing)."""

from __future__ import annotations

import subprocess
import sys
import time

from edtsc_bringup.api.bench import ChildCpuSampler
from edtsc_bringup.api.bench_chain import ROLES, chain_topology
from edtsc_bringup.api.graph import CRITICAL_PATH, GRAPH


def test_chain_has_the_graphs_critical_path_hops_and_message_types() -> None:
    topology = chain_topology()
    assert tuple(topology) == ROLES and set(ROLES) == set(CRITICAL_PATH)
    graph = {s.executable: s for s in GRAPH}
    published = {t for _, pubs in topology.values() for t in pubs}
    for role, (subs, pubs) in topology.items():
        # a subset of the node's own topics, and every chain topic it reads in the graph
        assert set(subs) <= set(graph[role].subscribes()) and set(pubs) <= set(graph[role].publishes)
        assert set(subs) == set(graph[role].subscribes()) & published
        assert subs and pubs  # every member has inputs and an output: a closed loop of four hops
    assert topology["plant_node"][0] == ("/motors/voltage_command",)
    assert topology["integrator_node"][1] == ("/motors/voltage_command",)
    assert "/control/yaw" in topology["integrator_node"][0]
    assert "/estimation/lateral" in topology["yaw_controller_node"][0]


def test_sampler_counts_a_busy_childs_cpu_and_not_an_idle_ones() -> None:
    busy = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.6: pass\n"
    with ChildCpuSampler(period=0.02) as sampler:
        idle = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1.5)"])
        worker = subprocess.Popen([sys.executable, "-c", busy])
        time.sleep(0.3)  # both started (interpreter start-up is CPU before the mark)
        sampler.mark()
        worker.wait()
        idle.wait()
    cpu = sampler.cpu_seconds()
    # both are "python" processes: named by their first non-interpreter argument, "-c"
    assert set(cpu) == {"-c"}
    # the busy child burns 0.6 s of CPU in total, of which at most ~0.3 s before the mark; the idle one ~0
    assert 0.25 < cpu["-c"] < 1.0  # (upper bound: its interpreter start-up may fall after the mark on a loaded host)


def test_sampler_finds_a_child_started_after_the_mark_at_its_next_scan_of_proc() -> None:
    # between two scans of all of /proc the sampler reads only the children it knows; a later child is found at
    # the next scan (RESCAN_EVERY periods) and counts from 0, its interpreter start-up included
    busy = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.5: pass\n"
    with ChildCpuSampler(period=0.01) as sampler:
        first = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(2.0)"])
        time.sleep(0.1)
        sampler.mark()
        later = subprocess.Popen([sys.executable, "-S", "-c", busy])
        later.wait()
        time.sleep(ChildCpuSampler.RESCAN_EVERY * 0.01 * 3)  # a scan of /proc happens meanwhile
        first.wait()
    cpu = sampler.cpu_seconds()
    assert cpu.get("-S", 0.0) > 0.4, cpu  # the later child, named by its first non-interpreter argument

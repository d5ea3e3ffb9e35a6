"""The ROS engine: every node of the graph as its own process, started through the executables ``ros2 run`` finds.

Isolation: the run gets its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. The core nodes are
managed nodes started unconfigured (``autostart:=false``); the launcher's own small node is their lifecycle
manager: it configures them all, then activates them all (``/<node>/change_state``), waits until every topic
of the graph has its publishers and subscribers, then releases the plant with a latched /sim/start. The plant
ends the run (latched /sim/done), the recorder closes the bag once it holds every step, then the other nodes get
SIGINT. Ctrl-C stops every process; the recorder still closes a readable bag.

Faults (``--fault``, issue 15): an eighth process, the fault relay (edtsc_bringup.fault_relay_node), takes over the
faulted topics: their publishers are remapped to ``<topic>/raw`` (``--ros-args -r``) and the relay publishes what
the fault stage delivers, with notices of what it withholds so that lockstep goes on (edtsc_common.fault_wire). The
recorder reads the plant's raw topics (the bag holds what the plant published, as in process). ``node.kill``: the
launcher SIGKILLs the node when the relay says the sim reached T, logs it, reports it on /diagnostics and in the
bag's metadata (``edtsc.node_kill``), and the run goes on without it (the integrator killed: the plant reads the
notices too and runs each step without a command on zero torque, its inverters' command timeout).
``foreign.command@T:D``: one more process, edtsc_bringup.foreign_publisher, publishes the token-less command on
/motors/voltage_command from T for D (stamped as the step of the /clock it follows); the plant rejects and counts it
whatever the arrival order (its token check comes before the step match), so lockstep stays deterministic.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from edtsc_bringup.api.result import RunResult, run_custom_data
from edtsc_common import topics
from edtsc_common.config import Config
from edtsc_common.errors import GraphError
from edtsc_common.fault_wire import KILL_TOPIC, NOTICE_TOPIC, RelayPlan, raw_topic, relay_plan
from edtsc_common.faults import FaultSpec
from edtsc_common.node_specs import NODES, STACK_EXECUTABLE, NodeSpec, by_executable, by_name, stack_inputs
from edtsc_common.run import CONTROL_PERIOD, step_stamp_ns

T = topics
# the processes of a run, in start order: every node of the table (the plant, the five core nodes, the recorder)
GRAPH: tuple[NodeSpec, ...] = NODES
COMPOSITIONS = ("none", "stack")  # stack: the core nodes in one process (edtsc_bringup.stack_node)
# the processes of managed nodes: started unconfigured (autostart false), brought up by the launcher (_bring_up)
MANAGED_EXECUTABLES = frozenset({*(spec.executable for spec in NODES if spec.make_core is not None), STACK_EXECUTABLE})
RELAY_EXECUTABLE = "fault_relay_node"  # (edtsc_bringup) the fault stage of a run with --fault
FOREIGN_EXECUTABLE = "foreign_publisher"  # (edtsc_bringup) the second command publisher of foreign.command


def executable_path(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``: exactly the lookup ``ros2 run`` performs through ament_index."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise GraphError(f"{package}: package not found in AMENT_PREFIX_PATH (source env.sh)") from exc
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise GraphError(f"{package} {executable}: no executable at {path}")
    return path


def expected_endpoints(values: Mapping[str, Any] | None = None, compose: str = "none") -> dict[str, tuple[int, int]]:
    """Topic -> (publishers, subscriptions) the complete graph has with parameter ``values`` (a previous-step
    input disabled by its parameter is not subscribed; None: every input enabled), derived from GRAPH.

    ``compose`` ``stack``: the core nodes read each other on the stack's in-process bus (edtsc_common.local_bus),
    not over DDS, and the stack reads each topic from outside it once (its bus bridge)."""
    counts: dict[str, list[int]] = {}
    for spec in GRAPH:
        for name in spec.publishes_for(values):
            counts.setdefault(name, [0, 0])[0] += 1
        if compose == "stack" and spec.make_core is not None:
            continue
        for name in spec.subscribes(values):
            counts.setdefault(name, [0, 0])[1] += 1
    if compose == "stack":
        for name in stack_inputs():
            counts.setdefault(name, [0, 0])[1] += 1
    # /diagnostics has several publishers that only show up once they publish; not a start condition
    counts.pop(T.DIAGNOSTICS.name, None)
    return {k: (v[0], v[1]) for k, v in counts.items()}


def relayed_endpoints(expected: Mapping[str, tuple[int, int]], plan: RelayPlan, *, notices: bool,
                      ) -> dict[str, tuple[int, int]]:
    """``expected`` with the fault relay of ``plan`` in the graph: each faulted plant topic's publisher writes its
    raw topic, read by the relay and the recorder (so the contract topic has one reader fewer, and the relay as
    its publisher); the killed node's outputs go through the relay; the notices (``notices``: read by every core
    node) and the kill request (read by the launcher); the relay's tick on the driver input."""
    out = dict(expected)
    if not plan.active:
        return out
    for name in plan.plant_topics:
        publishers, subscribers = out[name]
        out[raw_topic(name)] = (publishers, 2)
        out[name] = (1, subscribers - 1)
    for name in plan.killed_outputs:
        out[raw_topic(name)] = (1, 1)
    # read by every core node, and by the plant when its command may be withheld (its command timeout)
    readers = sum(spec.make_core is not None for spec in GRAPH) + int(plan.withholds(T.VOLTAGE.name))
    out[NOTICE_TOPIC] = (1, readers if notices else 0)
    if plan.killed:
        out[KILL_TOPIC] = (1, 1)
        if T.DRIVER.name not in plan.plant_topics:
            publishers, subscribers = out[T.DRIVER.name]
            out[T.DRIVER.name] = (publishers, subscribers + 1)
    return out


def foreign_endpoints(expected: Mapping[str, tuple[int, int]]) -> dict[str, tuple[int, int]]:
    """``expected`` with the foreign publisher in the graph: one more publisher of the voltage command, one more
    reader of /clock."""
    out = dict(expected)
    publishers, subscribers = out[T.VOLTAGE.name]
    out[T.VOLTAGE.name] = (publishers + 1, subscribers)
    publishers, subscribers = out.get(T.CLOCK.name, (1, 0))
    out[T.CLOCK.name] = (publishers, subscribers + 1)
    return out


def split_foreign(faults: Sequence[FaultSpec]) -> tuple[tuple[FaultSpec, ...], FaultSpec | None]:
    """(the relay's faults, the one ``foreign.command`` or None); GraphError for a second one (one process)."""
    foreign = [f for f in faults if f.kind == "foreign.command"]
    if len(foreign) > 1:
        raise GraphError(f"--fault {foreign[1].text}: one foreign.command per ROS run (one foreign publisher)")
    return tuple(f for f in faults if f.kind != "foreign.command"), (foreign[0] if foreign else None)


def nested_parameters(values: Mapping[str, Any]) -> dict[str, Any]:
    """Flat dotted keys -> the nested mapping a ROS params file holds (rcl joins the levels with dots)."""
    root: dict[str, Any] = {}
    for key, value in values.items():
        node = root
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return root


def sil_transport(config: Config) -> dict[str, str]:
    """The SIL launcher's QoS profile and pairing policy (config/car.yaml defaults are a car's), and the
    integrator engaged from the first step.

    Lockstep: the lossless profile and exact stamps (deterministic; every node answers every step). Realtime: a
    car's, ``car`` QoS and the newest samples: a node behind the wall clock reads through shallow queues and
    never computes on a backlog of stale steps (with the lossless profile's 1000-deep queues a composed stack
    fell seconds behind: docs/measurements.md) nor waits for a step that the plant skipped. The plant's own
    topics stay lossless (it publishes them with the lockstep profile, which a volatile reader matches) and the
    recorder reads every topic through a deep reliable volatile queue, so the bag still holds every step the
    plant ran and every message the nodes published.
    """
    lockstep = config["run.clock"].value == "lockstep"
    return {"qos.profile": "lockstep" if lockstep else "car", "sync.policy": "exact" if lockstep else "latest",
            "command.engaged": True}


def write_params_file(config: Config, path: Path) -> Path:
    """One ROS parameter file for every node of the graph (``/**``: all nodes), with :func:`sil_transport`."""
    values = config.with_values(sil_transport(config), origin="SIL launcher").values_dict()
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": nested_parameters(values)}}, sort_keys=True))
    return path


def isolated_environment(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@contextlib.contextmanager
def reserved_domain_id() -> Iterator[int]:
    """A ROS_DOMAIN_ID that no other EDTSC-SIL run on this machine holds, for as long as the context lasts.

    Two runs on one domain would exchange messages and both record the other's steps. Each id 1..100 (inside the
    port range every RMW accepts) has a lock file in the temp directory; a run holds an exclusive flock on its
    id's file, which the kernel releases however the run ends (even kill -9). The search starts at an id spread
    by the pid, so parallel runs rarely even meet.
    """
    first = os.getpid() % 100
    for i in range(100):
        domain_id = 1 + (first + i) % 100
        fd = os.open(Path(tempfile.gettempdir()) / f"edtsc-ros-domain-{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        try:
            yield domain_id
        finally:
            os.close(fd)
        return
    raise GraphError("no free ROS_DOMAIN_ID: 100 EDTSC-SIL runs hold one each on this machine")


def run_graph(
    config: Config,
    *,
    out: Path,
    progress: Callable[[float, float], None] | None = None,
    match_timeout: float = 60.0,
    end_timeout: float = 30.0,
    compose: str = "none",
    faults: Sequence[FaultSpec] = (),
    realtime_priority: int = 0,
) -> RunResult:
    """Run the graph; ``compose`` ``stack`` starts the five core nodes as one ``edtsc_stack`` process; ``faults``:
    parsed ``--fault`` specs through the fault relay (module docstring; not with ``stack``); ``realtime_priority``
    > 0: a realtime run's control path SCHED_FIFO at that priority (FIFO_EXECUTABLES)."""
    if compose not in COMPOSITIONS:
        raise GraphError(f"compose must be one of {', '.join(COMPOSITIONS)}, got {compose!r}")
    if faults and compose != "none":
        raise GraphError("--fault: the fault relay runs with the seven-process graph only (--compose none)")
    if realtime_priority and config["run.clock"].value != "realtime":
        raise GraphError("--rt-priority: realtime runs only (lockstep is deterministic whatever the scheduling)")
    with reserved_domain_id() as domain_id:
        return _run_graph(config, domain_id=domain_id, out=out, progress=progress, match_timeout=match_timeout,
                          end_timeout=end_timeout, compose=compose, faults=tuple(faults),
                          realtime_priority=realtime_priority)


def graph_processes(compose: str = "none") -> list[tuple[str, Path]]:
    """(executable, path) of every process of the graph: seven, or three with the core nodes composed."""
    processes = []
    for spec in GRAPH:
        if compose == "stack" and spec.make_core is not None:
            if not processes or processes[-1][0] != STACK_EXECUTABLE:
                processes.append((STACK_EXECUTABLE, executable_path("edtsc_bringup", STACK_EXECUTABLE)))
            continue
        processes.append((spec.executable, executable_path(spec.package, spec.executable)))
    return processes


def count_files(workdir: Path, plan: RelayPlan, faults: Sequence[FaultSpec], *, lockstep: bool) -> dict[str, Path]:
    """Executable -> the file its published counts go to (edtsc_common.published_counts), in a faulted lockstep run
    of the seven-process graph (none otherwise): the plant, every core node but a killed one (SIGKILL: it writes
    nothing, and what the recorder holds of it came through the relay), the relay, the foreign publisher."""
    if not (faults and lockstep):
        return {}
    executables = [spec.executable for spec in GRAPH if spec.executable != "recorder_node"
                   and spec.name != plan.killed]
    if plan.active:
        executables.append(RELAY_EXECUTABLE)
    if split_foreign(faults)[1] is not None:
        executables.append(FOREIGN_EXECUTABLE)
    (workdir / "published").mkdir(exist_ok=True)
    return {executable: workdir / "published" / f"{executable}.json" for executable in executables}


def _node_arguments(executable: str, config: Config, *, workdir: Path, out: Path, plan: RelayPlan,
                    faults: Sequence[FaultSpec], expected: Mapping[str, tuple[int, int]]) -> list[str]:
    """The ``--ros-args`` of one process beyond the parameter file; ``expected``: the graph's endpoint counts."""
    lockstep = config["run.clock"].value == "lockstep"
    counts = count_files(workdir, plan, faults, lockstep=lockstep)
    args: list[str] = []
    if executable in counts and executable != RELAY_EXECUTABLE:
        args += ["-p", f"published_counts_file:={counts[executable]}"]
    if executable == "plant_node":
        args += ["-p", "run.wait_for_start:=true", "-p", "run.recorder_flow_control:=true"]
        if not lockstep:  # how many readers each of its topics has: the realtime start waits until they match
            written = [raw_topic(name) if name in plan.plant_topics else name  # a faulted one: the relay's input
                       for name in by_executable("plant_node").publishes]
            readers = [f"{name}={expected[name][1]}" for name in written if name in expected]
            args += ["-p", f"run.expected_readers:=[{','.join(readers)}]"]
        if lockstep and plan.withholds(T.VOLTAGE.name):  # the integrator killed: its command timeout's notices
            args += ["-p", "fault_notices:=true"]
    if executable in MANAGED_EXECUTABLES:  # the launcher drives their transitions (_bring_up)
        args += ["-p", "autostart:=false"]
        if plan.active and lockstep:
            args += ["-p", "fault_notices:=true"]
    if executable == FOREIGN_EXECUTABLE:
        foreign = split_foreign(faults)[1]
        return [*args, "-p", f"start:={float(foreign.start)!r}", "-p", f"duration:={float(foreign.duration)!r}",
                "-p", "linger:=true"]  # up until the run ends: its last status reaches the recorder
    if executable == RELAY_EXECUTABLE:
        relay = {"faults": [f.text for f in split_foreign(faults)[0]], "seed": int(config["run.seed"].value),
                 "report_file": str(workdir / "fault_lost.yaml"),
                 "published_counts_file": str(counts.get(RELAY_EXECUTABLE, "")),
                 "qos": {"profile": sil_transport(config)["qos.profile"]}}
        (workdir / "relay.yaml").write_text(yaml.safe_dump({"/**": {"ros__parameters": relay}}))
        return ["--params-file", str(workdir / "relay.yaml")]
    if executable == "recorder_node":
        custom = workdir / "custom_data.yaml"
        data = run_custom_data(config, "ros")
        if faults:
            data["edtsc.faults"] = json.dumps([f.text for f in faults])
        custom.write_text(yaml.safe_dump(data))
        args += ["-p", f"output:={out}", "-p", f"custom_data_file:={custom}"]
        whole = by_executable("plant_node").publishes
        if faults and lockstep:  # the plant's topics whole, and the cores' outputs no notice can name
            whole = plan.whole_topics()
        if faults:
            late = [str(workdir / "fault_lost.yaml"), str(workdir / "node_kill.yaml")]
            args += ["-p", f"late_custom_data_files:=[{','.join(late)}]"]
            if lockstep:
                args += ["-p", f"progress_topics:=[{','.join(whole)}]",
                         "-p", f"published_counts_files:=[{','.join(str(f) for f in counts.values())}]"]
        if faults or not lockstep:  # see recorder_node: only the plant must be whole (realtime)
            args += ["-p", f"required_topics:=[{','.join(whole)}]"]
        if not lockstep:  # the progress the realtime plant awaits at its end: its own topics, which it never skips
            args += ["-p", f"progress_topics:=[{','.join(whole)}]"]
    node = "recorder" if executable == "recorder_node" else next(
        (spec.name for spec in GRAPH if spec.executable == executable), "")
    for name in plan.remaps(node):
        args += ["-r", f"{name}:={raw_topic(name)}"]
    return args


def _run_graph(config: Config, *, domain_id: int, out: Path, progress: Callable[[float, float], None] | None,
               match_timeout: float, end_timeout: float, compose: str, faults: tuple[FaultSpec, ...] = (),
               realtime_priority: int = 0) -> RunResult:
    env = isolated_environment(domain_id)
    out = Path(out)
    if out.exists():
        raise GraphError(f"{out}: output bag already exists")
    executables = graph_processes(compose)
    relayed, foreign = split_foreign(faults)
    if foreign is not None and config["command.interface"].value != "voltage":
        raise GraphError(f"--fault {foreign.text}: the foreign publisher sends volts; needs command.interface voltage")
    plan = relay_plan(relayed, CONTROL_PERIOD)
    if plan.active:
        executables.append((RELAY_EXECUTABLE, executable_path("edtsc_bringup", RELAY_EXECUTABLE)))
    if foreign is not None:
        executables.append((FOREIGN_EXECUTABLE, executable_path("edtsc_bringup", FOREIGN_EXECUTABLE)))
    lockstep = config["run.clock"].value == "lockstep"
    workdir = Path(tempfile.mkdtemp(prefix="edtsc-graph-"))
    params_file = write_params_file(config, workdir / "params.yaml")
    processes: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}
    started = time.perf_counter()
    expected = _run_endpoints(config, compose, plan, foreign=foreign is not None, lockstep=lockstep)
    killer = _Killer(plan, workdir / "node_kill.yaml") if plan.killed else None
    counted = count_files(workdir, plan, faults, lockstep=lockstep)  # the publishers that report their counts
    try:
        for executable, path in executables:
            args = [str(path), "--ros-args"]
            if executable != RELAY_EXECUTABLE:
                args += ["--params-file", str(params_file)]
            args += _node_arguments(executable, config, workdir=workdir, out=out, plan=plan, faults=faults,
                                    expected=expected)
            logs[executable] = workdir / f"{executable}.log"
            processes[executable] = _start_process(executable, args, env=env, log=logs[executable], lockstep=lockstep,
                                                   realtime_priority=realtime_priority)
        steps, run_wall = _supervise(processes, logs, domain_id=domain_id, progress=progress,
                                     match_timeout=match_timeout, end_timeout=end_timeout, expected=expected,
                                     killer=killer, counted=tuple(counted))
    except BaseException:  # Ctrl-C included: every node gets SIGINT, the recorder closes its bag
        _stop_all(processes)
        raise
    recorder_code = processes["recorder_node"].returncode
    plant_code = processes["plant_node"].returncode
    if plant_code != 0:
        raise GraphError(f"plant_node exited with code {plant_code}: {_tail(logs['plant_node'])}")
    if recorder_code != 0 or not out.is_dir():
        raise GraphError(f"recorder_node exited with code {recorder_code}: {_tail(logs['recorder_node'])}")
    # the real-time factor counts from the release of the plant to its last step: process start-up and
    # discovery (a few seconds for seven Python processes) are not part of the simulation
    return RunResult(bag=out, steps=steps, sim_time=steps * CONTROL_PERIOD, wall_time=run_wall, complete=True,
                     setup_time=time.perf_counter() - started - run_wall)


def _run_endpoints(config: Config, compose: str, plan: RelayPlan, *, foreign: bool, lockstep: bool,
                   ) -> dict[str, tuple[int, int]]:
    """Topic -> (publishers, subscriptions) of this run's graph: the nodes', with the fault relay of ``plan`` and
    the foreign publisher when they run."""
    expected = expected_endpoints(config.values_dict(), compose)
    if plan.active:
        expected = relayed_endpoints(expected, plan, notices=lockstep)
    return foreign_endpoints(expected) if foreign else expected


def _start_process(executable: str, args: list[str], *, env, log: Path, lockstep: bool,
                   realtime_priority: int) -> subprocess.Popen:
    """One node process in its own session, its output to ``log``, scheduled by :func:`_child_setup`."""
    setup = _child_setup(executable, batch=lockstep, fifo_priority=realtime_priority)
    with open(log, "wb") as out:
        try:
            return subprocess.Popen(args, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                    preexec_fn=setup)
        except subprocess.SubprocessError as exc:  # the child's setup raised: SCHED_FIFO refused
            raise GraphError(f"--rt-priority {realtime_priority}: SCHED_FIFO refused for {executable} "
                             f"(needs root, CAP_SYS_NICE or an rtprio limit >= it): {exc}") from exc


def _supervise(processes, logs, *, domain_id, progress, match_timeout, end_timeout, expected,
               killer: _Killer | None = None, counted: Sequence[str] = ()) -> tuple[int, float]:
    """Wait for the graph to match, release the plant, show progress, wait for the plant and the recorder to end
    (``counted``: the processes whose published counts the recorder awaits, ended once the plant is done).
    Returns (steps run, wall time of the run proper [s])."""
    launcher = _LauncherNode(domain_id, kill_requests=killer is not None)
    try:
        _bring_up(launcher, processes, logs, timeout=match_timeout)
        _wait_for_match(launcher, processes, logs, expected=expected, match_timeout=match_timeout)
        launcher.start()
        run_wall = _wait_for_end(launcher, processes, logs, progress=progress, end_timeout=end_timeout,
                                 killer=killer, counted=counted)
        for _ in range(20):  # the latched /sim/done may still be on its way
            if launcher.done_steps:
                break
            launcher.spin()
    finally:
        _stop_all({k: p for k, p in processes.items() if k not in ("plant_node", "recorder_node")})
        launcher.close()
    return (launcher.done_steps[-1] if launcher.done_steps else 0), run_wall


class _LauncherNode:
    """The launcher's own small node on the run's domain: endpoint counts, the latched /sim/start it publishes,
    the plant's /sim/done (steps run) and its once-a-second /diagnostics status (progress)."""

    def __init__(self, domain_id: int, *, kill_requests: bool = False) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from std_msgs.msg import UInt64

        from edtsc_common.ros_node import LATCHED_QOS

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("edtsc_launcher", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_time = 0.0  # [s] the plant's progress
        self.done_steps: list[int] = []
        self.done_at = 0.0  # perf_counter time of /sim/done
        # progress from the plant's once-a-second status, not from the 200 Hz /clock: the launcher shares the
        # two cores with the graph and must not cost it a callback per step
        self.node.create_subscription(DiagnosticArray, T.DIAGNOSTICS.name, self._on_diagnostics, 50)
        self.node.create_subscription(UInt64, T.DONE, self._on_done, LATCHED_QOS)
        self._start = self.node.create_publisher(UInt64, T.START, LATCHED_QOS)
        self._uint64 = UInt64
        self._lifecycle_clients: dict[str, Any] = {}
        self.kill_step: int | None = None  # the fault relay's node.kill request (edtsc_common.fault_wire)
        if kill_requests:
            self.node.create_subscription(UInt64, KILL_TOPIC, self._on_kill, LATCHED_QOS)
            self._diagnostics = self.node.create_publisher(DiagnosticArray, T.DIAGNOSTICS.name, 10)

    def _on_kill(self, msg: Any) -> None:
        self.kill_step = int(msg.data)

    def report(self, stamp_ns: int, name: str, message: str, values: Mapping[str, str]) -> None:
        """One ERROR status of the launcher on /diagnostics (the recorder records it)."""
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        array.status = [DiagnosticStatus(level=DiagnosticStatus.ERROR, name=name, message=message,
                                         hardware_id="edtsc-sil",
                                         values=[KeyValue(key=k, value=v) for k, v in values.items()])]
        self._diagnostics.publish(array)

    def change_states(self, names: Sequence[str], transition: int, *, timeout: float,
                      check: Callable[[], None]) -> list[str]:
        """Request lifecycle ``transition`` (lifecycle_msgs/Transition id) of every node in ``names`` at once,
        through its ``/<name>/change_state`` service; the names that refused or did not answer within ``timeout``
        [s]. ``check`` runs between spins (it raises when a node process died)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        clients = {name: self._lifecycle_clients.get(name) or self.node.create_client(ChangeState,
                                                                                      f"/{name}/change_state")
                   for name in names}
        self._lifecycle_clients.update(clients)
        deadline = time.monotonic() + timeout
        while not all(client.service_is_ready() for client in clients.values()):
            if time.monotonic() > deadline:
                return [name for name, client in clients.items() if not client.service_is_ready()]
            check()
            self.spin()
        futures = {name: client.call_async(ChangeState.Request(transition=Transition(id=transition)))
                   for name, client in clients.items()}
        while not all(future.done() for future in futures.values()) and time.monotonic() < deadline:
            check()
            self.spin()
        return [name for name, future in futures.items()
                if not (future.done() and future.result() is not None and future.result().success)]

    def _on_done(self, msg: Any) -> None:
        self.done_steps.append(int(msg.data))
        self.sim_time = int(msg.data) * CONTROL_PERIOD
        self.done_at = time.perf_counter()

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == "plant":
                self.sim_time = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def missing(self, expected: Mapping[str, tuple[int, int]]) -> dict[str, tuple[int, int, tuple[int, int]]]:
        """Topic -> (publishers, subscriptions, wanted) of every topic short of ``expected``."""
        node = self.node
        return {name: (node.count_publishers(name), node.count_subscribers(name), want)
                for name, want in expected.items()
                if node.count_publishers(name) < want[0] or node.count_subscribers(name) < want[1]}

    def spin(self, timeout: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def start(self) -> None:
        self._start.publish(self._uint64(data=0))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


def _bring_up(launcher: _LauncherNode, processes, logs, *, timeout: float) -> None:
    """The lifecycle manager's part: configure every core node (parameters, warm-up), then activate them all
    (their endpoints open), each transition requested of all nodes at once so their warm-ups overlap. A node
    that refuses is a GraphError naming it, with the tail of its log (the reason it logged)."""
    from lifecycle_msgs.msg import Transition

    names = [spec.name for spec in NODES if spec.make_core is not None]
    for transition, label in ((Transition.TRANSITION_CONFIGURE, "configure"),
                              (Transition.TRANSITION_ACTIVATE, "activate")):
        failed = launcher.change_states(names, transition, timeout=timeout,
                                        check=lambda: _check_alive(processes, logs, allow=()))
        if failed:
            process = {spec.name: spec.executable for spec in NODES}
            detail = "; ".join(f"{name}: {_tail(logs.get(process[name]) or logs[STACK_EXECUTABLE])}"
                               for name in failed)
            raise GraphError(f"{label} failed or timed out after {timeout:g} s: {detail}")


def _wait_for_match(launcher: _LauncherNode, processes, logs, *, expected, match_timeout: float) -> None:
    """Until every topic has its publishers and subscribers (GraphError after ``match_timeout`` [s])."""
    deadline = time.monotonic() + match_timeout
    while True:
        _check_alive(processes, logs, allow=())
        missing = launcher.missing(expected)
        if not missing:
            break
        if time.monotonic() > deadline:
            detail = ", ".join(f"{k} pubs {p}/{w[0]} subs {s}/{w[1]}" for k, (p, s, w) in sorted(missing.items()))
            raise GraphError(f"graph not matched within {match_timeout:g} s: {detail}")
        launcher.spin()
    # discovery seen from here; give the endpoints a moment to match each other before the first sample
    settle = time.monotonic() + 0.5
    while time.monotonic() < settle:
        launcher.spin()


class _Killer:
    """``node.kill``: SIGKILL of the named node's process when the fault relay asks (the sim reached T), reported
    on stderr, on /diagnostics (``launcher/node.kill``, ERROR) and in ``report_file`` (the bag's
    ``edtsc.node_kill``, read by the recorder when it closes)."""

    def __init__(self, plan: RelayPlan, report_file: Path) -> None:
        self.node = plan.killed
        self.executable = by_name(plan.killed).executable
        self.report_file = report_file
        self.done = False

    def poll(self, launcher: _LauncherNode, processes) -> None:
        if self.done or launcher.kill_step is None:
            return
        self.done = True
        step = launcher.kill_step
        proc = processes[self.executable]
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        report = {"node": self.node, "executable": self.executable, "pid": proc.pid, "step": step,
                  "sim_time": step * CONTROL_PERIOD, "returncode": proc.returncode}
        print(f"edtsc: node.kill: {self.executable} (pid {proc.pid}) SIGKILLed at sim step {step} "
              f"(t = {step * CONTROL_PERIOD:g} s), exit code {proc.returncode}; the run goes on without it",
              file=sys.stderr)
        launcher.report(step_stamp_ns(step), "launcher/node.kill", f"{self.node} SIGKILLed at step {step}",
                        {k: str(v) for k, v in report.items()})
        self.report_file.write_text(yaml.safe_dump({"edtsc.node_kill": json.dumps(report)}))


def _wait_for_end(launcher: _LauncherNode, processes, logs, *, progress, end_timeout: float,
                  killer: _Killer | None = None, counted: Sequence[str] = ()) -> float:
    """From the release of the plant until the plant and the recorder have exited; the run's wall time [s]. Once
    the plant is done, the ``counted`` processes get SIGINT: they write their published counts as they end, which
    the recorder waits for before it closes the bag (edtsc_common.published_counts)."""
    run_started = time.perf_counter()
    last_report = 0.0
    plant, recorder = processes["plant_node"], processes["recorder_node"]
    allow = ["plant_node", "recorder_node"]
    while plant.poll() is None or recorder.poll() is None:
        launcher.spin()
        if killer is not None:
            killer.poll(launcher, processes)
            if killer.done:
                allow.append(killer.executable)
        _check_alive(processes, logs, allow=allow)
        now = time.perf_counter()
        if progress is not None and now - last_report > 0.5 and not launcher.done_steps:  # (then: the final one)
            progress(launcher.sim_time, now - run_started)
            last_report = now
        plant_code = plant.poll()
        if plant_code not in (None, 0):
            raise GraphError(f"plant_node exited with code {plant_code}: {_tail(logs['plant_node'])}")
        if plant_code == 0 and recorder.poll() is None:
            _stop_all({k: processes[k] for k in counted if k != "plant_node"})
            try:
                recorder.wait(timeout=end_timeout)
            except subprocess.TimeoutExpired as exc:
                raise GraphError(f"recorder_node did not finish within {end_timeout:g} s") from exc
    run_wall = (launcher.done_at or time.perf_counter()) - run_started
    if progress is not None:
        progress(launcher.sim_time, run_wall)
    return run_wall


# Scheduling of the node processes (Linux). In lockstep every node runs under SCHED_BATCH: a node woken by a
# message then does not preempt the process still publishing the step's other messages (with the default policy the
# plant, publishing four chain inputs to three to five readers each, was preempted by the first woken estimator
# and the step's serial part grew: docs/measurements.md). SCHED_BATCH needs no privilege and changes no priority.
# Realtime runs keep the default policy: there a timer wake-up must not wait for the running process's time slice.
# The recorder is also off the critical path (plant -> estimators -> controllers -> integrator -> plant; the plant
# only waits for it beyond run.recorder_flow_control's lag), so it runs at a lower priority, in the gaps the
# chain leaves while a message is in flight, instead of taking a core from the next node of the chain (nice 10
# against nice 19 and SCHED_IDLE: docs/measurements.md).
RECORDER_NICENESS = 10

# A realtime run with ``realtime_priority`` P > 0 (``edtsc sim --rt-priority P``) runs its control path (the plant,
# the core nodes or the stack, the fault relay) SCHED_FIFO at priority P, as a car's control computer runs its
# control loop: a timer or message wake-up then preempts every ordinary process at once instead of waiting for the
# running one's time slice. On this 2-core host shared with other work that took a composed realtime run from
# 40 % missed deadlines to 0.1 % (docs/measurements.md). The recorder, off the path, runs SCHED_FIFO one priority
# below (P - 1, at least 1): the path preempts it, ordinary load does not (at nice 10 under SCHED_OTHER it lost the
# last 125 steps of every topic at load 8, the plant's acknowledgement wait ran out first). Needs root,
# CAP_SYS_NICE or an RLIMIT_RTPRIO of at least P: refused otherwise (GraphError naming it).
FIFO_EXECUTABLES = frozenset({*(spec.executable for spec in NODES if spec.executable != "recorder_node"),
                              STACK_EXECUTABLE, RELAY_EXECUTABLE})


# Lockstep also splits the launcher's CPUs in two: the critical path (plant, lateral estimator, yaw controller,
# integrator: sequential by nature) on the first half, the nodes working beside it (torque observer, slip
# controller, recorder) on the second, so side work never takes the core the chain's next node needs and no process
# migrates between cores (docs/measurements.md). With one CPU nothing is pinned.
CRITICAL_PATH = ("plant_node", "lateral_estimator_node", "yaw_controller_node", "integrator_node")


def _cpu_set(executable: str) -> set[int] | None:
    try:
        available = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    if len(available) < 2:
        return None
    half = len(available) // 2
    # the composed stack holds the critical path's three core nodes: it shares their half with the plant
    # the fault relay sits on the path too: a faulted topic reaches the chain through it
    critical = executable in (*CRITICAL_PATH, STACK_EXECUTABLE, RELAY_EXECUTABLE)
    return set(available[:half] if critical else available[half:])


def _child_setup(executable: str, *, batch: bool, fifo_priority: int = 0) -> Callable[[], None]:
    """What a node's child process does between fork and exec."""
    cpus = _cpu_set(executable)
    fifo = 0
    if fifo_priority > 0:
        fifo = fifo_priority if executable in FIFO_EXECUTABLES else max(1, fifo_priority - 1)

    def setup() -> None:
        _die_with_parent()
        if fifo:  # asked for explicitly: a refusal raises, and Popen reports it in the parent
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo))
        # scheduling is a speed hint only: a container or OS that refuses one runs the node without it
        with contextlib.suppress(AttributeError, OSError):
            if batch:
                os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        with contextlib.suppress(OSError):
            if executable == "recorder_node":
                os.nice(RECORDER_NICENESS)
        with contextlib.suppress(AttributeError, OSError):
            if batch and cpus is not None:
                os.sched_setaffinity(0, cpus)

    return setup


def _die_with_parent() -> None:
    """Child side of fork: get SIGINT when the launcher dies, however it dies (Linux prctl PR_SET_PDEATHSIG),
    so a killed launcher never leaves node processes behind."""
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(pr_set_pdeathsig, signal.SIGINT)


def _check_alive(processes, logs, *, allow) -> None:
    for name, proc in processes.items():
        code = proc.poll()
        if code is not None and name not in allow:
            raise GraphError(f"{name} exited early with code {code}: {_tail(logs[name])}")


def _tail(path: Path, lines: int = 3) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return "(no log)"
    return " | ".join(text[-lines:]) if text else "(no output)"


def _stop_all(processes: Mapping[str, subprocess.Popen], timeout: float = 10.0) -> None:
    """SIGINT (the clean ROS shutdown path), then SIGKILL whatever is still running after ``timeout``."""
    for proc in processes.values():
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGINT)
    deadline = time.monotonic() + timeout
    for proc in processes.values():
        remaining = max(0.1, deadline - time.monotonic())
        try:
            proc.wait(timeout=remaining)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            print(f"edtsc: {proc.args[0]} did not stop on SIGINT; killed", file=sys.stderr)

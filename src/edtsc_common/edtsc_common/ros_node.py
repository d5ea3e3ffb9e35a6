"""Thin rclpy scaffolding shared by every EDTSC-SIL node: stamp-synchronised inputs, QoS, diagnostics, main().

A step node subscribes to the topics of its inputs and hands every message to its
:class:`~edtsc_common.stamp_sync.StampSynchronizer`, which pairs them by header stamp (the 5 ms control step they
belong to) and applies the previous-step rule; the node calls its core exactly once per complete step, in stamp
order. That makes a node's output a pure function of the step's inputs, whatever order DDS delivers them in: the
property behind "the ROS graph and the in-process engine agree bit for bit".
"""

from __future__ import annotations

import contextlib
import os
import queue
import struct
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from edtsc_common.cdr import FastDeserializer, FastSerializer
from edtsc_common.errors import EdtscError
from edtsc_common.fault_wire import NOTICE_TOPIC, decode_notice
from edtsc_common.local_bus import LocalBus
from edtsc_common.published_counts import PublishedCounts
from edtsc_common.qos import LOCKSTEP_QOS, publisher_qos, subscription_qos
from edtsc_common.run import STEP_NS
from edtsc_common.stamp_sync import StampSynchronizer
from edtsc_common.topics import DIAGNOSTICS, Topic, message_class

# Reliable, deep, transient-local queues: in lockstep nothing may be dropped, a slow recorder must not lose
# samples, and an endpoint that matches a moment late (discovery is pairwise, so the launcher seeing every
# endpoint does not mean every pair has matched) still receives the first steps from the writer's history.
STEP_QOS = LOCKSTEP_QOS  # the lockstep profile's per-step QoS (edtsc_common.qos): recorder, player, plant
LATCHED_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
DIAGNOSTIC_PERIOD_STEPS = 200  # a status every 1 s of sim time, and at once when the status changes


class BackgroundPublisher:
    """Publishes messages nobody in the control loop waits for (the plant's /clock, ground truth and step timing:
    recorder-only) from a thread of lower priority, so they never hold up the loop's own messages.

    A DDS publish costs 50-100 us of CPU in the lockstep graph; the plant's three recorder-only publishes each
    step otherwise sit between its chain outputs and the next woken node on a 2-core machine. rclpy releases the
    GIL while publishing. Order per publisher is kept (one FIFO queue); :meth:`flush` returns once everything
    queued is published, before the node signals its end.
    """

    def __init__(self, *, niceness: int = 10) -> None:
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._niceness = niceness
        self._thread = threading.Thread(target=self._run, name="background-publisher", daemon=True)
        self._thread.start()

    def publish(self, publisher: Any, data: bytes) -> None:
        self._queue.put((publisher, data))

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until everything queued so far is published; False if that took longer than ``timeout`` [s]."""
        done = threading.Event()
        self._queue.put((None, done))
        return done.wait(timeout)

    def _run(self) -> None:
        with contextlib.suppress(AttributeError, OSError):  # Linux: a thread's own nice value, by its thread id
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self._niceness)
        get = self._queue.get
        while True:
            publisher, data = get()
            if publisher is None:
                data.set()
                continue
            try:
                publisher.publish(data)
            except Exception as exc:  # a publisher destroyed at shutdown: drop the message, keep the thread
                print(f"background publisher: message dropped ({exc.__class__.__name__}: {exc})", file=sys.stderr)


class StepNode(Node):
    """Base of the estimator and controller nodes. Subclasses set the inputs and implement :meth:`compute`."""

    def __init__(self, node_name: str, *, inputs: Sequence[tuple[str, Topic]], outputs: Sequence[Topic]):
        super().__init__(node_name)
        self._sync = StampSynchronizer([name for name, _ in inputs])
        self._last_stamp = -1  # the step being or last computed: the stamp of a status published meanwhile
        self._steps = 0
        self._status: tuple[bytes, str] = (DiagnosticStatus.OK, "ok")
        self.malformed_messages = 0
        self._inputs = tuple(inputs)
        self._previous_inputs: tuple[tuple[str, Topic], ...] = ()
        self._outputs = tuple(outputs)
        self._step_publishers: dict[str, tuple[Any, Callable[[int, Any], bytes]]] = {}
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS.name, 10)
        self._bus: LocalBus | None = None  # a composed stack's in-process bus (edtsc_common.local_bus)
        self._bus_handles: list[tuple[str, Any]] = []
        # what this node published per topic, written to published_counts_file when it ends (the SIL launcher's,
        # for the bag's edtsc.published: edtsc_common.published_counts); "" = not written
        self.published = PublishedCounts(node_name)
        self._published_counts_file = self.declare_parameter("published_counts_file", "").value

    @property
    def dropped_steps(self) -> int:
        """Incomplete steps given up by the synchroniser."""
        return self._sync.dropped_steps

    @property
    def status(self) -> tuple[bytes, str]:
        """(DiagnosticStatus level, message): the health the node reports on /diagnostics."""
        return self._status

    def open_endpoints(self, *, previous_step_inputs: Sequence[tuple[str, Topic]] = (), qos_profile: str = "lockstep",
                       sync_policy: str = "exact", trigger: str | None = None, max_age_ns: int = 10_000_000,
                       bus: LocalBus | None = None, notices: bool = False, tolerant: bool = False) -> None:
        """Create the step publishers and the input subscriptions: the last call of a subclass's ``__init__``,
        after its core is warmed up. The launcher releases the plant once every endpoint is matched, so a node
        whose endpoints exist is ready to keep pace (announced before a first-time numba compilation, a node in a
        realtime run missed its first seconds while the plant already ran). ``previous_step_inputs``: (name,
        topic) of the inputs taken from the previous step (stamp_sync module docstring); they may depend on
        parameters. ``qos_profile``: ``lockstep`` or ``car`` (edtsc_common.qos); ``sync_policy``, ``trigger``,
        ``max_age_ns``: the synchroniser's (edtsc_common.stamp_sync). ``bus``: in a composed stack, the inputs
        come from the process's :class:`~edtsc_common.local_bus.LocalBus` instead of DDS readers, and every output
        goes to it as well as out over DDS. ``notices``: lockstep with a fault stage, the fault relay's notices of
        withheld messages resolve steps (edtsc_common.fault_wire); ``tolerant``: such a step is computed with None
        for the withheld inputs (the node that publishes every period) instead of skipped."""
        self._previous_inputs = tuple(previous_step_inputs)
        self._sync = StampSynchronizer([name for name, _ in self._inputs], [name for name, _ in self._previous_inputs],
                                       policy=sync_policy, trigger=trigger, max_age=max_age_ns,
                                       period_ns=STEP_NS if notices else None, tolerant=tolerant)
        # (publisher, serialiser): outputs go out as CDR bytes packed straight from the dataclass
        self._step_publishers.update({
            t.name: (self.create_publisher(message_class(t.msgtype), t.name, publisher_qos(t.name, qos_profile)),
                     FastSerializer(t).serialize)
            for t in self._outputs
        })
        inputs = (*self._inputs, *self._previous_inputs)
        if notices:
            self._open_notices(inputs)
        self._bus = bus
        if bus is not None:
            self._bus_handles = [bus.subscribe(topic.name, self._make_bus_handler(name)) for name, topic in inputs]
            self._subscriptions_opened = []
            return
        self._subscriptions_opened = [
            self.create_subscription(message_class(topic.msgtype), topic.name,
                                     self._make_callback(name, FastDeserializer(topic)),
                                     subscription_qos(topic.name, qos_profile), raw=True)
            for name, topic in inputs]

    def _open_notices(self, inputs: Sequence[tuple[str, Topic]]) -> None:
        by_topic: dict[str, list[str]] = {}
        for name, topic in inputs:
            by_topic.setdefault(topic.name, []).append(name)

        def on_notice(msg: String) -> None:
            try:
                stamp, withheld = decode_notice(msg.data)
            except ValueError:
                self.malformed_messages += 1
                return
            for topic_name in withheld & by_topic.keys():
                for name in by_topic[topic_name]:
                    for step in self._sync.withhold(name, stamp):
                        self._compute_step(step.stamp, step.values)

        self._notice_subscription = self.create_subscription(String, NOTICE_TOPIC, on_notice, STEP_QOS)

    @property
    def open_outputs(self) -> tuple[str, ...]:
        """The output topics with an open publisher (none before activation or after deactivation)."""
        return tuple(self._step_publishers)

    def close_endpoints(self) -> None:
        """Destroy the step publishers and input subscriptions (a deactivated managed node is silent)."""
        for subscription in getattr(self, "_subscriptions_opened", ()):
            self.destroy_subscription(subscription)
        self._subscriptions_opened = []
        if getattr(self, "_notice_subscription", None) is not None:
            self.destroy_subscription(self._notice_subscription)
            self._notice_subscription = None
        if self._bus is not None:
            for handle in self._bus_handles:
                self._bus.unsubscribe(handle)
        self._bus, self._bus_handles = None, []
        for publisher, _ in self._step_publishers.values():
            self.destroy_publisher(publisher)
        self._step_publishers = {}

    def publish_output(self, topic_name: str, stamp: int, value: Any) -> None:
        """Publish one value on an open step output, counted (the neutral command of a deactivating integrator, the
        timer's steps; a computed step's outputs are published inline in _compute_step, the same three lines)."""
        publisher, serialize = self._step_publishers[topic_name]
        publisher.publish(serialize(stamp, value))
        self.published.add(topic_name)

    def close(self) -> None:
        """On every exit path (run_node): the published counts to ``published_counts_file``, if one is set."""
        if self._published_counts_file:
            self.published.write(self._published_counts_file)

    def _make_callback(self, name: str, deserializer: FastDeserializer) -> Callable[[bytes], None]:
        def callback(raw: bytes) -> None:
            try:
                stamp, value = deserializer.deserialize(raw)
            except struct.error:
                self.malformed_messages += 1  # truncated bytes: dropped, counted in the diagnostics
                return
            self.receive(name, stamp, value)

        return callback

    def _make_bus_handler(self, name: str) -> Callable[[int, Any], None]:
        def handler(stamp: int, value: Any) -> None:
            self.receive(name, stamp, value)

        return handler

    def receive(self, name: str, stamp: int, value: Any) -> None:
        """One decoded message of input ``name`` (what the subscription callbacks call): computes every step it
        completes."""
        for step in self._sync.add(name, stamp, value):
            self._compute_step(step.stamp, step.values, step.dt)

    def _compute_step(self, stamp: int, inputs: dict[str, Any], dt: float | None = None) -> None:
        self._last_stamp = stamp
        bus = self._bus
        for topic_name, value in self.compute(inputs, dt):
            if bus is not None:  # the siblings first: the chain's next node computes before this DDS send
                bus.publish(topic_name, stamp, value)
            publisher, serialize = self._step_publishers[topic_name]
            publisher.publish(serialize(stamp, value))
            self.published.add(topic_name)
        self._steps += 1
        if self._steps % DIAGNOSTIC_PERIOD_STEPS == 0:
            self.publish_status(stamp)

    def compute(self, inputs: dict[str, Any], dt: float | None = None) -> list[tuple[str, Any]]:
        """The core call: domain inputs by name -> ``[(topic name, domain value), ...]``; ``dt`` [s]: the step's
        measured period (``sync.policy latest``), None for the configured one (exact stamps, lockstep)."""
        raise NotImplementedError

    def set_status(self, level: bytes, message: str) -> None:
        """Record the node's health (``level``: DiagnosticStatus.OK, WARN or ERROR); a change is published at once."""
        if (level, message) != self._status:
            self._status = (level, message)
            self.publish_status(self._last_stamp)

    def status_values(self) -> dict[str, str]:
        values = {"steps": str(self._steps), "dropped_steps": str(self.dropped_steps),
                  "malformed_messages": str(self.malformed_messages)}
        if self._sync.policy == "latest":  # steps not computed because an input was stale, per input
            values.update({f"stale_steps.{name}": str(n) for name, n in self._sync.stale_steps.items()})
        return values

    def publish_extra_status(self, name: str, level: int, message: str, values: dict[str, str]) -> None:
        """One more status of this node on /diagnostics (the input watchdog's), stamped as the last step."""
        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(max(self._last_stamp, 0), 1_000_000_000)
        status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id="edtsc-sil")
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array.status = [status]
        self._diagnostics.publish(array)

    def publish_status(self, stamp_ns: int) -> None:
        array = DiagnosticArray()
        stamp_ns = max(stamp_ns, 0)
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        level, message = self._status
        status = DiagnosticStatus(level=level, name=self.get_name(), message=message,
                                  hardware_id="edtsc-sil")
        status.values = [KeyValue(key=k, value=v) for k, v in self.status_values().items()]
        array.status = [status]
        self._diagnostics.publish(array)


def run_node(name: str, factory: Callable[[], Node | Sequence[Node]], args: Sequence[str] | None = None) -> int:
    """init, spin, shutdown; a domain error (e.g. a bad parameter) is one line on stderr and exit code 2.

    ``factory`` builds one node, or several that then share one executor in this process (a composed
    deployment: ``edtsc_stack``). A node with a ``done`` future (the plant, the recorder) ends the process when it
    completes; the others spin until SIGINT. A single node with a ``poll()`` method runs it in a loop instead of
    an executor (it takes its messages itself and sleeps between turns; it gets no timers). A node's ``close()``
    runs on every exit path (the recorder finalises its bag there).
    """
    rclpy.init(args=args)
    nodes: list[Node] = []
    try:
        built = factory()
        nodes = list(built) if isinstance(built, (list, tuple)) else [built]
        _spin(name, nodes)
        return max(int(getattr(node, "exit_code", 0)) for node in nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except EdtscError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return 0


def _spin(name: str, nodes: Sequence[Node]) -> None:
    """Spin ``nodes`` on one executor (or the single polling node's own loop) until a ``done`` completes."""
    poll = getattr(nodes[0], "poll", None) if len(nodes) == 1 else None  # the recorder drains its own readers
    executor = None
    if poll is None:
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
    done = [d for d in (getattr(node, "done", None) for node in nodes) if d is not None]
    # an explicit spin_once loop: rclpy 7.1.6's EventsExecutor.spin() and spin_until_future_complete()
    # busy-wait at 100 % CPU and ignore SIGINT (measured here); spin_once with a timeout does neither
    profile_dir = os.environ.get("EDTSC_PROFILE_DIR")  # developer aid: cProfile each node of a run
    profiler = None
    if profile_dir:
        import cProfile

        profiler = cProfile.Profile()
        profiler.enable()
    try:
        while rclpy.ok() and not any(d.done() for d in done):
            if poll is not None:
                poll()
            else:
                executor.spin_once(timeout_sec=0.2)
    finally:
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(os.path.join(profile_dir, f"{name}.prof"))


def make_executor() -> Any:
    """rclpy's EventsExecutor (several-fold less overhead per callback than the wait-set executors, which is what
    bounds the lockstep real-time factor); EDTSC_EXECUTOR=single selects the SingleThreadedExecutor instead."""
    if os.environ.get("EDTSC_EXECUTOR", "events") == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()

"""recorder_node: records every contract topic, serialised (no deserialisation), into a rosbag2 MCAP bag.

Parameters: ``output`` (bag directory to create), ``done_timeout`` [s], ``custom_data_file`` (YAML of the
metadata's custom data), ``late_custom_data_files`` (YAML files read when the bag closes, for what is known only
during the run: the fault relay's lost counts, the launcher's node.kill report), ``published_counts_files``
(the publishers' count files: the bag closes once they are all there, or COUNTS_TIMEOUT after the last step, and
their union is ``edtsc.published``, edtsc_common.published_counts), ``required_topics``, ``progress_topics``. The
bag's log time of each message is its header stamp (sim time), so lockstep bags are deterministic. The node ends by
itself once the plant's latched
/sim/done says N steps were run and every per-step topic holds N messages (or after ``done_timeout``, then the
bag is marked incomplete and the exit code is 1). Ctrl-C closes the bag too: it stays readable, with metadata.

The recorder polls instead of being woken by an executor for every message: every ``POLL_PERIOD`` it runs its own
executor's ``spin_once(timeout_sec=0)`` until a turn delivers nothing, so one wake-up takes a poll's worth of
messages (13 a step; a lone message costs several times what one of a batch does, docs/bag_io.md). It uses rclpy's
public API only (rclpy 7.1.6 has no public take; the private ``Subscription.handle.take_message`` it used before
took a message for half the CPU, but the lockstep graph's real-time factor did not change measurably: same
document). The readers' queues (STEP_QOS: reliable, 1000 deep) hold many polls' worth, and the lockstep plant never
runs more than plant_node.RECORDER_MAX_LAG (30) steps ahead of what the recorder reports on /sim/recorded.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import yaml
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import UInt64

from edtsc_bringup.bagio import BagRecorder, cdr_stamp_ns
from edtsc_common import topics
from edtsc_common.errors import ParameterError
from edtsc_common.node_specs import by_name
from edtsc_common.published_counts import merge
from edtsc_common.qos import ANY_PROFILE_LOSSLESS_QOS
from edtsc_common.ros_node import LATCHED_QOS, STEP_QOS, message_class, run_node

__all__ = ["RecentMessages", "RecorderNode", "main"]

POLL_PERIOD = 0.01  # [s] between two drains of the readers: 2-5 steps of a lockstep run, 2 of a realtime one
FINAL_DIAGNOSTICS_GRACE = 0.2  # [s] of polling after the last step arrived, for the nodes' final statuses
COUNTS_TIMEOUT = 20.0  # [s] wall clock after the last step arrived, for the publishers' count files
# the topics whose re-sends are dropped: the plant's, the only publisher that re-sends (step 0, lockstep). Not the
# others: in realtime the integrator's period timer publishes one step per control period with the stamp of the
# newest sample it has, and inside a sensor dropout those steps can be byte-identical (/control/fis at level 1),
# yet each is a command period of its own that the bag must hold
RESENT_TOPICS = frozenset(t.name for t in by_name("plant").outputs)


class RecentMessages:
    """Which messages of a re-sending topic (RESENT_TOPICS: the plant's) were written already, to drop
    byte-identical re-sends (the plant re-sends step 0 until the graph is matched) and nothing else: a message of
    the same step with other bytes is recorded too, also when it arrives after later steps. Remembers the messages
    of the newest ``window`` stamps (a re-send older than those is written again: none happens, the re-sends are of
    step 0 before the run)."""

    def __init__(self, window: int = 64) -> None:
        self._window = window
        self._by_stamp: dict[int, set[bytes]] = {}

    def first(self, stamp: int, raw: bytes) -> bool:
        """True (and remembered) if no message of ``stamp`` with exactly these bytes was seen."""
        payloads = self._by_stamp.get(stamp)
        if payloads is None:
            payloads = self._by_stamp[stamp] = set()
            if len(self._by_stamp) > self._window:
                del self._by_stamp[min(self._by_stamp)]
        elif raw in payloads:
            return False
        payloads.add(bytes(raw))
        return True


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        output = self.declare_parameter("output", "").value
        self._done_timeout = self.declare_parameter("done_timeout", 10.0).value
        custom_file = self.declare_parameter("custom_data_file", "").value
        if not output:
            raise ParameterError("output: the bag directory to create is required (-p output:=DIR)")
        custom = yaml.safe_load(Path(custom_file).read_text()) if custom_file else {}
        # the run's topics: the contract, plus the current set-points with command.interface current
        recorded = topics.contract({"command.interface": self.declare_parameter("command.interface", "voltage").value})
        self._bag = BagRecorder(output, topics=recorded, custom={str(k): str(v) for k, v in (custom or {}).items()})
        self.done = Future()
        self.exit_code = 0
        self._expected: int | None = None
        self._done_at = 0.0
        # callbacks run only from poll(), which counts them to know when the readers are drained
        self._delivered = 0
        # the run's qos.profile (the launcher's parameter file): under 'car' the core nodes publish volatile, which
        # a transient-local reader would never match; a deep reliable volatile reader matches either profile
        profile = self.declare_parameter("qos.profile", "lockstep").value
        step_qos = STEP_QOS if profile == "lockstep" else ANY_PROFILE_LOSSLESS_QOS
        for topic in recorded:
            qos = 100 if topic is topics.DIAGNOSTICS else step_qos
            self.create_subscription(message_class(topic.msgtype), topic.name, self._writer_for(topic.name), qos,
                                     raw=True)
        self.create_subscription(UInt64, topics.DONE, self._on_done, LATCHED_QOS)
        self._progress = self.create_publisher(UInt64, topics.RECORDED, 10)
        # which topics must hold one message per step for the bag to be complete: all of them in lockstep; in
        # realtime only the plant's (a node that falls behind the wall clock skips steps, by design: what it
        # did publish is all recorded, and edtsc.short_topics says which topics have fewer messages)
        required = self.declare_parameter("required_topics", ["all"]).value
        self._required = (list(recorded) if list(required) == ["all"]
                          else [topics.BY_NAME[name] for name in required])
        # the progress the lockstep plant waits for (/sim/recorded): every per-step topic, or those named (a faulted
        # lockstep run: the estimates have gaps, the plant's and the integrator's topics none)
        progress = self.declare_parameter("progress_topics", ["all"]).value
        self._per_step = [t.name for t in recorded if t.per_step and (list(progress) == ["all"]
                                                                            or t.name in progress)]
        self._late_files = [f for f in self.declare_parameter("late_custom_data_files", [""]).value if f]
        # the publishers' count files (edtsc_common.published_counts): waited for before the bag closes, then
        # written into its metadata as edtsc.published
        self._count_files = [f for f in self.declare_parameter("published_counts_files", [""]).value if f]
        self._complete_at: float | None = None
        self._executor = EventsExecutor()
        self._executor.add_node(self)

    def _writer_for(self, name: str):
        bag = self._bag
        seen = RecentMessages() if name in RESENT_TOPICS else None

        def write(raw: bytes) -> None:
            self._delivered += 1
            stamp = cdr_stamp_ns(raw)
            if seen is not None and not seen.first(stamp, raw):
                return  # the plant re-sends step 0 if the graph was not fully matched yet: keep one copy
            bag.write(name, raw, stamp)

        return write

    def poll(self) -> None:
        """One turn of the node's loop (run_node calls it instead of spinning an executor): deliver every message
        the readers hold, report the progress (/sim/recorded) and check completeness, sleep until the next poll."""
        started = time.monotonic()
        spin_once = self._executor.spin_once
        while True:
            before = self._delivered
            spin_once(timeout_sec=0)
            if self._delivered == before:
                break
        self._check_complete()
        time.sleep(max(0.0, POLL_PERIOD - (time.monotonic() - started)))

    def _on_done(self, msg: UInt64) -> None:
        self._delivered += 1
        self._expected = int(msg.data)
        self._done_at = time.monotonic()

    def _check_complete(self) -> None:
        if not self.done.done():  # how far the bag is complete: the lockstep plant never runs too far ahead
            counts = self._bag.counts
            self._progress.publish(UInt64(data=min(counts[name] for name in self._per_step)))
        if self._expected is None or self.done.done():
            return
        missing = self._bag.missing(self._expected, self._required)
        if not missing and self._count_files and merge(self._count_files)[1]:
            # every step is in; the publishers' counts come when they end (the launcher ends them after the plant)
            now = time.monotonic()
            if self._complete_at is None:
                self._complete_at = now
            if now - self._complete_at > COUNTS_TIMEOUT:
                self.get_logger().error(f"no published counts after {COUNTS_TIMEOUT:g} s from: "
                                        f"{', '.join(merge(self._count_files)[1])}")
                self._close()
            return
        if not missing:
            # every step is in; the nodes' last /diagnostics (the plant's final status, with its missed deadlines,
            # goes out just before /sim/done, on another topic) get a short grace to arrive too
            now = time.monotonic()
            if self._complete_at is None:
                self._complete_at = now
            if now - self._complete_at >= FINAL_DIAGNOSTICS_GRACE:
                self._close()
        elif time.monotonic() - self._done_at > self._done_timeout:
            summary = ", ".join(f"{k} {v}/{self._expected}" for k, v in sorted(missing.items()))
            self.get_logger().error(f"bag incomplete after {self._done_timeout:g} s: {summary}")
            self.exit_code = 1
            self._close()

    def _late_custom_data(self) -> dict[str, str]:
        extra: dict[str, str] = {}
        if self._count_files:
            published, absent = merge(self._count_files)
            extra["edtsc.published"] = json.dumps(published)
            if absent:
                extra["edtsc.published_missing"] = ",".join(absent)
        for name in self._late_files:
            path = Path(name)
            if path.is_file():
                extra.update({str(k): str(v) for k, v in (yaml.safe_load(path.read_text()) or {}).items()})
        return extra

    def _close(self) -> None:
        complete = self._bag.close(steps=self._expected, extra=self._late_custom_data(), required=self._required)
        if not complete:
            self.exit_code = 1
        if not self.done.done():
            self.done.set_result(complete)

    def close(self) -> None:
        """Every exit path (end of run, Ctrl-C, error) leaves a closed, readable bag."""
        if not self.done.done():
            complete = self._bag.close(steps=self._expected, extra=self._late_custom_data(), required=self._required)
            print(f"recorder_node: bag closed early at {self._bag.path} (complete: {str(complete).lower()})",
                  file=sys.stderr)
        self._executor.shutdown(timeout_sec=0)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("recorder_node", RecorderNode, args))


if __name__ == "__main__":
    main()

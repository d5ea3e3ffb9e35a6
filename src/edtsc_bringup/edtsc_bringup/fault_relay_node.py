"""fault_relay_node: the ROS engine's fault stage (``edtsc sim --engine ros --fault SPEC``, issue 15).

A thin rclpy shell over the pure :class:`edtsc_common.faults.FaultStage` (the in-process engine's own) and the
relay plan of :mod:`edtsc_common.fault_wire`: it reads each faulted topic on ``<topic>/raw`` (the publisher is
remapped there by the launcher), asks the stage what the subscribers receive, and publishes that on the contract
topic with the same stamp (a delayed message carries the value of its original step and the stamp of the step it
is delivered in: in lockstep time is the stamps, and that is what the in-process engine's cores see). For each
message withheld it publishes a notice (fault_wire module docstring) so that lockstep goes on.

``node.kill``: the killed node's outputs are forwarded up to the kill step and dropped from it on, with a notice
per step (ticked by the plant's driver input); at the kill step the relay asks the launcher for the SIGKILL
(latched :data:`~edtsc_common.fault_wire.KILL_TOPIC`).

QoS (parameter ``qos.profile``, the run's): in lockstep every endpoint has the lossless step profile, as the nodes
it stands between. In a realtime run (``car``) it reads through deep reliable volatile queues, which match both
the plant's lossless publishers and the killed node's volatile ones (the integrator's command, reliable with a
deadline), and it publishes each contract topic with the profile of its role (edtsc_common.qos), as the node it
stands in for would: the plant's command subscription requests a deadline that only such a publisher offers.
In realtime the relayed topics take one more hop (not measured).

Parameters: ``faults`` (string array of specs), ``seed`` (run.seed), ``qos.profile``, ``report_file`` (YAML
written on each change of the lost counts: ``edtsc.fault_lost``, which the recorder adds to the bag's metadata),
``published_counts_file``
(the killed node's outputs it published, written when it ends: edtsc_common.published_counts).
"""

from __future__ import annotations

import json
import os
import struct
import sys
from pathlib import Path
from typing import Any

import yaml
from rclpy.node import Node
from std_msgs.msg import String, UInt64

from edtsc_common import topics
from edtsc_common.cdr import FastDeserializer, FastSerializer
from edtsc_common.errors import FaultSpecError
from edtsc_common.fault_wire import KILL_TOPIC, NOTICE_TOPIC, encode_notice, raw_topic, relay_plan, unpublished_closure
from edtsc_common.faults import FaultStage, parse_fault
from edtsc_common.published_counts import PublishedCounts
from edtsc_common.qos import ANY_PROFILE_LOSSLESS_QOS, profile_of, publisher_qos
from edtsc_common.ros_node import LATCHED_QOS, STEP_QOS, message_class, run_node
from edtsc_common.run import CONTROL_PERIOD, STEP_NS

__all__ = ["FaultRelayNode", "main"]


class FaultRelayNode(Node):
    """The relay of one run (module docstring)."""

    def __init__(self) -> None:
        super().__init__("fault_relay")
        specs = list(self.declare_parameter("faults", [""]).value)
        seed = int(self.declare_parameter("seed", 1).value)
        self._profile = profile_of({"qos.profile": self.declare_parameter("qos.profile", "lockstep").value})
        self._read_qos = STEP_QOS if self._profile == "lockstep" else ANY_PROFILE_LOSSLESS_QOS
        self._report_file = self.declare_parameter("report_file", "").value
        # what the recorder records from the relay: the killed node's outputs (edtsc_common.published_counts)
        self._counts_file = self.declare_parameter("published_counts_file", "").value
        self.published = PublishedCounts(self.get_name())
        faults = [parse_fault(text) for text in specs if text]
        if not faults:
            raise FaultSpecError("fault_relay: no faults given (-p faults:=[SPEC, ...])")
        self._stage = FaultStage(faults, seed=seed, dt=CONTROL_PERIOD)
        self._plan = relay_plan(faults, CONTROL_PERIOD)
        self._notices = self.create_publisher(String, NOTICE_TOPIC, STEP_QOS)
        self._kill_request = self.create_publisher(UInt64, KILL_TOPIC, LATCHED_QOS)
        self._kill_requested = False
        self._killed_closure = unpublished_closure(self._plan.killed_outputs)
        self._ticked = -1
        self.forwarded: dict[str, int] = {}
        for name in self._plan.plant_topics:
            self._relay(topics.BY_NAME[name], self._on_plant_message)
        for name in self._plan.killed_outputs:
            self._relay(topics.BY_NAME[name], self._on_killed_output)
        if self._plan.killed and topics.DRIVER.name not in self._plan.plant_topics:
            deserializer = FastDeserializer(topics.DRIVER)
            self.create_subscription(message_class(topics.DRIVER.msgtype), topics.DRIVER.name,
                                     lambda raw: self._tick(deserializer.deserialize(raw)[0]), self._read_qos,
                                     raw=True)

    def _relay(self, topic, handler) -> None:
        publisher = self.create_publisher(message_class(topic.msgtype), topic.name,
                                          publisher_qos(topic.name, self._profile))  # lockstep: STEP_QOS itself
        serialize = FastSerializer(topic).serialize
        deserializer = FastDeserializer(topic)

        newest = [-1]

        def callback(raw: bytes) -> None:
            try:
                stamp, value = deserializer.deserialize(raw)
            except struct.error:
                return  # truncated bytes: what a node would drop too
            if stamp <= newest[0]:
                return  # a re-sent step (the plant repeats step 0 while the graph matches): the stage saw it once
            newest[0] = stamp
            handler(topic.name, publisher, serialize, raw, stamp, value)

        self.create_subscription(message_class(topic.msgtype), raw_topic(topic.name), callback, self._read_qos,
                                 raw=True)

    def _on_plant_message(self, name: str, publisher, serialize, raw: bytes, stamp: int, value: Any) -> None:
        step = stamp // STEP_NS
        delivery = self._stage.deliver(name, step, value)
        if delivery is None:
            self._notify(stamp, unpublished_closure((name,)))
            self._report()
        else:  # unchanged: the publisher's own bytes; changed (or delayed): packed anew, stamped as this step
            publisher.publish(raw if delivery.value is value else serialize(stamp, delivery.value))
            self.forwarded[name] = self.forwarded.get(name, 0) + 1
        if name == topics.DRIVER.name and self._plan.killed:
            self._tick(stamp)

    def _on_killed_output(self, name: str, publisher, _serialize, raw: bytes, stamp: int, _value: Any) -> None:
        if stamp // STEP_NS < self._plan.kill_step:
            publisher.publish(raw)
            self.forwarded[name] = self.forwarded.get(name, 0) + 1
            self.published.add(name)

    def _tick(self, stamp: int) -> None:
        """The plant published step ``stamp``: from the kill step on, the killed node's outputs will not come."""
        step = stamp // STEP_NS
        if step <= self._ticked:
            return  # the plant re-sends step 0 while the graph matches
        self._ticked = step
        if step < self._plan.kill_step:
            return
        if not self._kill_requested:  # the command of step k_T - 1 is in: every output before k_T was relayed
            self._kill_requested = True
            self._kill_request.publish(UInt64(data=self._plan.kill_step))
            self.get_logger().warning(f"node.kill: {self._plan.killed}'s outputs end at step "
                                      f"{self._plan.kill_step}; asking the launcher for its SIGKILL")
        for name in self._plan.killed_outputs:
            self._stage.lost[name] = self._stage.lost.get(name, 0) + 1
        self._notify(stamp, self._killed_closure)
        self._report()

    def close(self) -> None:
        """On every exit path (run_node): the published counts to ``published_counts_file``, if one is set."""
        if self._counts_file:
            self.published.write(self._counts_file)

    def _notify(self, stamp: int, names) -> None:
        self._notices.publish(String(data=encode_notice(stamp, names)))

    def _report(self) -> None:
        """The lost counts so far, written atomically for the recorder (the bag's ``edtsc.fault_lost``)."""
        if not self._report_file:
            return
        path = Path(self._report_file)
        temporary = path.with_suffix(".tmp")
        temporary.write_text(yaml.safe_dump({"edtsc.fault_lost": json.dumps(dict(sorted(self._stage.lost.items())))}))
        os.replace(temporary, path)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node("fault_relay_node", FaultRelayNode, args))


if __name__ == "__main__":
    main()

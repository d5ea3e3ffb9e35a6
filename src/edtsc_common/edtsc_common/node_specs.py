"""The node graph, declared once: every node's inputs, outputs, core and warm-up (no rclpy).

Derived from :data:`NODES`: the launcher's process list and expected endpoints (``edtsc_bringup.api.graph``),
``launch/sil.launch.py``, the generic estimator and controller node (``edtsc_common.core_node.CoreNode``: its
subscriptions, publications, warm-up and health status), and the in-process engine's step order, record order and
warm-up (``edtsc_bringup.api.engine``, ``edtsc_bringup.api.cores``). Adding an input to a core is one edit here
(and the core's ``step`` signature).

A core's ``step`` takes its same-step inputs in ``inputs`` order, then its previous-step inputs in
``previous_step_inputs`` order, and returns its outputs in ``outputs`` order (one value for one output, a tuple
for several). The cores are named by import path (``make_core``) so this module imports no core package: the
estimator and controller packages depend on edtsc_common, not the other way round.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus  # the level constants only (a message class, not the ROS runtime)

from edtsc_common import signals as W
from edtsc_common import topics as T
from edtsc_common.local_bus import external_topics
from edtsc_common.topics import Topic

__all__ = ["NODES", "STACK_EXECUTABLE", "NodeSpec", "PreviousStepInput", "by_executable", "by_name", "core_nodes",
           "stack_inputs", "step_order"]

# (level: a DiagnosticStatus constant, message), or None to leave the node's status as it is
Status = tuple[bytes, str] | None


@dataclass(frozen=True)
class PreviousStepInput:
    """An input taken from the step the node computed last (ros_node module docstring, docs/ARCHITECTURE.md).

    ``enabled_by``: a bool parameter key; when false the node does not subscribe and the core gets None."""

    name: str
    topic: Topic
    enabled_by: str | None = None

    def enabled(self, values: Mapping[str, Any]) -> bool:
        return self.enabled_by is None or bool(values.get(self.enabled_by, True))


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph.

    name: ROS node name (and /diagnostics status name); package, executable: what ``ros2 run`` starts;
    inputs: (argument name, topic) synchronised by header stamp; previous_step_inputs: see
    :class:`PreviousStepInput`; outputs: topics published per step; make_core: ``"module:function"`` building the
    core from flat config values (None: not a core node, e.g. the plant); warm_up: arguments of one throw-away
    ``step`` before the first real one (signals.WARM_UP_IMU); status: ``(core, step result) -> Status``;
    trigger: under ``sync.policy: latest``, the input whose message starts a step: the one computed last from the
    newest IMU sample, so that a step never runs on the previous period's estimate of its own chain.
    """

    name: str
    package: str
    executable: str
    inputs: tuple[tuple[str, Topic], ...]
    outputs: tuple[Topic, ...]
    previous_step_inputs: tuple[PreviousStepInput, ...] = ()
    make_core: str | None = None
    warm_up: tuple[Any, ...] = ()
    status: Callable[[Any, Any], Status] | None = None
    trigger: str | None = None  # sync.policy latest: the input whose message starts a step (default: the first)
    engageable: bool = False  # the core has a mode and runs mode off until engaged (~/engage, command.engaged)
    # publishes on every control period whatever arrives (issue 15): its core takes None for an input not received
    # and a keyword now_ns [ns], the node's clock (the integrator: edtsc_control.fallback)
    every_period: bool = False
    # with command.interface current (config/car.yaml): the inputs and outputs instead of ``inputs``/``outputs``
    # (None: the same). The integrator adds /motors/current_command, the plant takes it, the recorder records it.
    current_inputs: tuple[tuple[str, Topic], ...] | None = None
    current_outputs: tuple[Topic, ...] | None = None

    def inputs_for(self, values: Mapping[str, Any] | None) -> tuple[tuple[str, Topic], ...]:
        """The same-step inputs with parameter ``values`` (None: the voltage interface)."""
        if self.current_inputs is not None and T.command_interface(values) == "current":
            return self.current_inputs
        return self.inputs

    def outputs_for(self, values: Mapping[str, Any] | None) -> tuple[Topic, ...]:
        """The outputs with parameter ``values`` (None: the voltage interface), in publish order."""
        if self.current_outputs is not None and T.command_interface(values) == "current":
            return self.current_outputs
        return self.outputs

    def publishes_for(self, values: Mapping[str, Any] | None) -> tuple[str, ...]:
        return tuple(topic.name for topic in self.outputs_for(values))

    @property
    def argument_names(self) -> tuple[str, ...]:
        """The core step's arguments in call order: same-step inputs, then previous-step inputs."""
        return (*(name for name, _ in self.inputs), *(p.name for p in self.previous_step_inputs))

    def subscribes(self, values: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """Topic names subscribed with these parameter ``values`` (None: every input enabled)."""
        previous = (p.topic.name for p in self.previous_step_inputs if values is None or p.enabled(values))
        return (*(topic.name for _, topic in self.inputs_for(values)), *previous)

    @property
    def publishes(self) -> tuple[str, ...]:
        return tuple(topic.name for topic in self.outputs)

    def core_factory(self) -> Callable[[Mapping[str, Any]], Any]:
        if self.make_core is None:
            raise TypeError(f"{self.name}: no core")
        module, _, function = self.make_core.partition(":")
        return getattr(importlib.import_module(module), function)

    def build_core(self, values: Mapping[str, Any]) -> Any:
        return self.core_factory()(values)


# --- health statuses (the node publishes a change at once on /diagnostics) -------------------------------------
def _estimate_status(_core: Any, estimate: Any) -> Status:
    if estimate.valid:
        return DiagnosticStatus.OK, "ok"
    return DiagnosticStatus.WARN, "non-finite input: last good estimate held"


def _torque_observer_status(core: Any, estimate: Any) -> Status:
    if estimate.valid and core.lateral_rejected:
        return DiagnosticStatus.WARN, "lateral estimate invalid or non-finite: speed reference without body slip"
    return _estimate_status(core, estimate)


def _integrator_status(core: Any, _result: Any) -> Status:
    rejected = getattr(core, "rejected_inputs", 0)
    if rejected:
        return DiagnosticStatus.WARN, f"{rejected} step(s) with non-finite inputs: fell back to a finite command"
    return None


# --- the graph ----------------------------------------------------------------------------------------------
NODES: tuple[NodeSpec, ...] = (
    # The plant publishes the chain's inputs, runs the command of step k, then reports it (/sim/step_timing, last)
    NodeSpec("plant", "edtsc_plant", "plant_node", inputs=(("command", T.VOLTAGE),),
             outputs=(T.CLOCK, T.IMU, T.WHEELS, T.MOTOR_FEEDBACK, T.DRIVER, T.GROUND_TRUTH, T.STEP_TIMING),
             current_inputs=(("command", T.CURRENT),)),
    NodeSpec("torque_observer", "edtsc_estimators", "torque_observer_node",
             inputs=(("feedback", T.MOTOR_FEEDBACK), ("wheels", T.WHEELS), ("imu", T.IMU), ("driver", T.DRIVER)),
             previous_step_inputs=(PreviousStepInput("lateral", T.LATERAL, "torque_observer.lateral_input"),),
             outputs=(T.TRACTION,), make_core="edtsc_estimators.factory:make_torque_observer", trigger="imu",
             warm_up=(W.WARM_UP_FEEDBACK, W.WARM_UP_WHEELS, W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_LATERAL),
             status=_torque_observer_status),
    NodeSpec("lateral_estimator", "edtsc_estimators", "lateral_estimator_node",
             inputs=(("imu", T.IMU), ("driver", T.DRIVER), ("wheels", T.WHEELS), ("feedback", T.MOTOR_FEEDBACK)),
             outputs=(T.LATERAL,), make_core="edtsc_estimators.factory:make_lateral_estimator", trigger="imu",
             warm_up=(W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_WHEELS, W.WARM_UP_FEEDBACK),
             status=_estimate_status),
    NodeSpec("yaw_controller", "edtsc_control", "yaw_controller_node",
             inputs=(("imu", T.IMU), ("driver", T.DRIVER), ("wheels", T.WHEELS), ("lateral", T.LATERAL),
                     ("traction", T.TRACTION)),
             outputs=(T.YAW,), make_core="edtsc_control.factory:make_yaw_controller", trigger="lateral",
             warm_up=(W.WARM_UP_IMU, W.WARM_UP_DRIVER, W.WARM_UP_WHEELS, W.WARM_UP_LATERAL, W.WARM_UP_TRACTION)),
    NodeSpec("slip_controller", "edtsc_control", "slip_controller_node",
             inputs=(("traction", T.TRACTION), ("driver", T.DRIVER)),
             outputs=(T.SLIP,), make_core="edtsc_control.factory:make_slip_controller", trigger="traction",
             warm_up=(W.WARM_UP_TRACTION, W.WARM_UP_DRIVER)),
    NodeSpec("integrator", "edtsc_control", "integrator_node",
             inputs=(("driver", T.DRIVER), ("yaw", T.YAW), ("slip", T.SLIP), ("traction", T.TRACTION),
                     ("feedback", T.MOTOR_FEEDBACK), ("wheels", T.WHEELS)),
             # feedback: the shaft speeds of the command gate's window; wheels: the zero-torque fallback's speeds
             outputs=(T.VOLTAGE, T.FIS), make_core="edtsc_control.factory:make_voltage_integrator", trigger="yaw",
             engageable=True, every_period=True, current_outputs=(T.VOLTAGE, T.FIS, T.CURRENT),
             warm_up=(W.WARM_UP_DRIVER, W.WARM_UP_YAW, W.WARM_UP_SLIP, W.WARM_UP_TRACTION, W.WARM_UP_FEEDBACK,
                      W.WARM_UP_WHEELS),
             status=_integrator_status),
    NodeSpec("recorder", "edtsc_bringup", "recorder_node",
             inputs=tuple((topic.name, topic) for topic in T.CONTRACT), outputs=(),
             current_inputs=tuple((topic.name, topic) for topic in T.contract({"command.interface": "current"}))),
)


# the composed deployment: every core node of NODES in one process (edtsc_bringup.stack_node, --compose stack)
STACK_EXECUTABLE = "edtsc_stack"


def by_name(name: str) -> NodeSpec:
    return next(spec for spec in NODES if spec.name == name)


def by_executable(executable: str) -> NodeSpec:
    return next(spec for spec in NODES if spec.executable == executable)


def core_nodes() -> tuple[NodeSpec, ...]:
    """The estimator and controller nodes (those with a core), in :data:`NODES` order."""
    return tuple(spec for spec in NODES if spec.make_core is not None)


def stack_inputs() -> tuple[str, ...]:
    """The topics the composed stack (edtsc_stack) reads from outside it: the core nodes' inputs that none of them
    publishes (the plant's sensors and driver input), each read once by the stack's bus bridge."""
    specs = core_nodes()
    return external_topics((name for spec in specs for name in spec.subscribes()),
                           (name for spec in specs for name in spec.publishes))


def step_order(specs: tuple[NodeSpec, ...], available: tuple[Topic, ...]) -> tuple[NodeSpec, ...]:
    """``specs`` in an order where every same-step input is available (given in ``available``, or published by an
    earlier spec); ties keep the given order. A cycle of same-step inputs is an error (a previous-step input breaks
    a cycle, as the torque observer's lateral input does)."""
    known = {topic.name for topic in available}
    remaining = list(specs)
    ordered: list[NodeSpec] = []
    while remaining:
        ready = next((s for s in remaining if all(topic.name in known for _, topic in s.inputs)), None)
        if ready is None:
            raise ValueError(f"same-step inputs form a cycle or are never published: {[s.name for s in remaining]}")
        ordered.append(ready)
        remaining.remove(ready)
        known.update(ready.publishes)
    return tuple(ordered)

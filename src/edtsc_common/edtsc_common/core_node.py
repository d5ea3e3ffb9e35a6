"""CoreNode: the one ROS node class of every estimator and controller, configured by its NodeSpec; a managed node.

A ``rclpy.lifecycle`` node (REP-2002 managed node):

- construction declares the parameters: only the keys its core reads, each with a descriptor (unit, source,
  range, read_only for the vehicle geometry: edtsc_common.ros_params), so ``ros2 param list`` and ``ros2 param
  describe`` work on an unconfigured node; ``ros2 param set`` is validated against the core's typed parameters
  and applied to the running core between two steps with its state kept (edtsc_common.retune), or refused with
  the reason naming the key (a key that changes the node's topics, START_UP_KEYS, at start-up only);
- **configure**: reads them, warms a throw-away core up (signals.WARM_UP_IMU) and builds the core;
- **activate**: opens the endpoints the spec lists; per step it calls ``core.step`` with the step's inputs,
  publishes the outputs and reports the spec's health status on /diagnostics. Under ``sync.policy latest`` each
  step first hands the core the stamps' measured period (``core.set_dt``, stamp_sync's bounded dt): the cores'
  filters and integrals then step over the true time between the samples, not the configured 5 ms; under
  ``exact`` (lockstep) nothing is passed and the configured period holds;
- **deactivate**: the integrator first publishes the neutral command (zero torque,
  :func:`edtsc_control.neutral.zero_torque_command`), then every endpoint closes;
- **cleanup** releases the core, **shutdown** everything.

The integrator is *engaged* separately: until then it runs mode ``off`` (the driver's differential command passes
through, no stability or traction correction), then ``run.mode``. ``command.engaged`` (config/car.yaml: false for
a car, the SIL launcher sets true) is the state at start-up; the service ``/integrator/engage``
(std_srvs/SetBool) changes it between two steps.

``autostart`` (parameter, default true: a bare ``ros2 run`` runs at once) configures and activates at start-up;
a bad parameter then stops the node with one line naming the key and exit code 2, as before. With
``-p autostart:=false`` a lifecycle manager drives the transitions (``/<node>/change_state``): the SIL launcher
(``edtsc sim``, api/graph.py) is one, configuring all five nodes, then activating them.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from std_srvs.srv import SetBool

from edtsc_common import qos
from edtsc_common.errors import EdtscError, ParameterError
from edtsc_common.health import OK, input_health
from edtsc_common.local_bus import LocalBus
from edtsc_common.node_specs import NodeSpec, by_name
from edtsc_common.retune import retune
from edtsc_common.ros_clock import RosClockNs
from edtsc_common.ros_node import StepNode, run_node
from edtsc_common.ros_params import declare_core_parameters
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_common.signals import MotorCurrent
from edtsc_common.stamp_sync import POLICIES
from edtsc_common.topics import CURRENT, VOLTAGE
from edtsc_common.watchdog import InputWatchdog

__all__ = ["NODE_KEYS", "CoreNode", "endpoint_options", "node_main"]

# the node's own settings (config/car.yaml), declared beside the keys its core reads; fixed after start-up
NODE_KEYS = ("qos.profile", "sync.policy", "sync.max_age", "watchdog.input_timeout", "watchdog.report_period")
# core keys that choose the node's shape (its topics), not a value of a step: refused at run time
START_UP_KEYS = ("scenario.name", "command.interface", "run.command_token")


class CoreNode(LifecycleNodeMixin, StepNode):
    """The managed node of one :class:`NodeSpec` (module docstring)."""

    def __init__(self, spec: NodeSpec, *, bus: LocalBus | None = None) -> None:
        StepNode.__init__(self, spec.name, inputs=spec.inputs, outputs=spec.outputs)
        self._local_bus = bus  # composed (edtsc_stack): inputs from the process's bus, not DDS readers
        LifecycleNodeMixin.__init__(self)
        self._spec = spec
        self._arguments = spec.argument_names
        self._output_names = tuple(topic.name for topic in spec.outputs)
        self._single_output = len(spec.outputs) == 1
        self._core: Any = None
        self._last_inputs: dict[str, Any] = {}
        self._watchdog: InputWatchdog | None = None  # from activation (_start_watchdog)
        self._every_period = False
        self._timer_stepping = False
        self._trigger_stamp = -1
        self._stamp_clock = True
        self._sim_now = -1
        self._ros_now = RosClockNs(self).now  # the watchdogs' clock off the stamps (edtsc_common.ros_clock)
        autostart = self.declare_parameter("autostart", True).value
        # the SIL launcher's, with a fault relay in a lockstep run (edtsc_common.fault_wire): steps resolve on its
        # notices of withheld messages; fixed at start-up, off by default (a car has no relay)
        self._fault_notices = bool(self.declare_parameter("fault_notices", False).value)
        self._config, self._values = declare_core_parameters(self, spec.core_factory(), extra_keys=NODE_KEYS)
        # the outputs follow command.interface (the integrator's current set-points), fixed at start-up
        self._outputs = spec.outputs_for(self._values)
        self._output_names = tuple(topic.name for topic in self._outputs)
        self._single_output = len(self._outputs) == 1
        self._pending_values: dict[str, Any] | None = None
        self._pending: tuple[Any, Any] | None = None  # (pristine core on the old values, on the pending ones)
        self._pending_changes: dict[str, Any] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.engaged = True
        if spec.engageable:  # the integrator: no correction until engaged (module docstring)
            self.engaged = bool(self.declare_parameter("command.engaged", self._config["command.engaged"].value,
                                                       engage_descriptor(self._config)).value)
            self.create_service(SetBool, "~/engage", self._on_engage)
        if autostart:
            self._configure()  # raises on a bad parameter: one line, exit code 2 (run_node)
            self.trigger_configure()
            self.trigger_activate()

    @property
    def core(self) -> Any:
        """The node's core (node_specs ``make_core``); None until configured."""
        return self._core

    # --- lifecycle transitions ---------------------------------------------------------------------------------
    def _configure(self) -> None:
        make_core = self._spec.core_factory()
        make_core(self._values).step(*self._spec.warm_up)  # no JIT stall in the first real step
        self._core = make_core(self._values)
        self._endpoint_options = endpoint_options(self._values, self._spec)
        self._apply_engagement()

    def _apply_engagement(self) -> None:
        if self._spec.engageable and self._core is not None:
            self._core.mode = self._values["run.mode"] if self.engaged else "off"

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        """``~/engage`` (std_srvs/SetBool): true applies run.mode's corrections from the next step, false
        returns to the driver's differential command alone (mode off)."""
        self.engaged = bool(request.data)
        self._apply_engagement()
        response.success = True
        response.message = f"{'engaged' if self.engaged else 'disengaged'}: mode " \
                           f"{self._core.mode if self._core is not None else 'not configured'}"
        return response

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self._core is None:
            try:
                self._configure()
            except EdtscError as exc:
                self.get_logger().error(str(exc))
                return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        values = self._values
        previous = [(p.name, p.topic) for p in self._spec.previous_step_inputs if p.enabled(values)]
        self._start_watchdog([name for name, _ in (*self._spec.inputs, *previous)])
        notices = self._fault_notices and self._endpoint_options["sync_policy"] == "exact"
        self.open_endpoints(previous_step_inputs=previous, bus=self._local_bus, notices=notices,
                            tolerant=notices and self._spec.every_period, **self._endpoint_options)
        return TransitionCallbackReturn.SUCCESS

    # --- input watchdog (issue 15) -------------------------------------------------------------------------------
    def _start_watchdog(self, names: list[str]) -> None:
        """Watch every subscribed input on the node's clock, and report on a timer (``watchdog.*``, car.yaml).

        The clock: under ``sync.policy exact`` (lockstep) the newest header stamp received, the sim time the
        graph has reached, so that a lockstep run's pauses (the plant waiting for the recorder) are not faults and
        a healthy lockstep run publishes nothing extra; otherwise the node's ROS clock (system or sim time)."""
        self._watch_names = tuple(names)
        self._stamp_clock = self._endpoint_options["sync_policy"] == "exact"
        self._sim_now = -1
        timeout = round(self._values["watchdog.input_timeout"] * 1e9)
        self._watchdog = InputWatchdog(dict.fromkeys(names, timeout), start_ns=self._watch_now())
        self._non_finite: set[str] = set()
        self._health_level = OK
        if getattr(self, "_health_timer", None) is None:
            self._health_timer = self.create_timer(self._values["watchdog.report_period"], self.report_health)
        # realtime: a node that publishes every period steps from a timer when its trigger stops (issue 15);
        # lockstep: on its trigger input, as every node (the in-process engine's rule, engine.py)
        self._every_period = self._spec.every_period and not self._stamp_clock
        self._received: dict[str, Any] = {}  # inputs received since the last step
        self._last_step_ns = self._watch_now()
        if self._every_period and getattr(self, "_period_timer", None) is None:
            self._period_timer = self.create_timer(CONTROL_PERIOD, self._period_step)

    def _watch_now(self) -> int:
        return max(self._sim_now, 0) if self._stamp_clock else self._ros_now()

    def receive(self, name: str, stamp: int, value: Any) -> None:
        if self._stamp_clock and stamp > self._sim_now:
            self._sim_now = stamp
        if self._watchdog is not None:
            finite = _finite(value)
            self._watchdog.sample(name, self._watch_now(), finite=finite)
            (self._non_finite.discard if finite else self._non_finite.add)(name)
        if self._every_period:
            self._received[name] = value
            if name == self._endpoint_options["trigger"]:  # the chain's stamp (the IMU sample it answers)
                self._trigger_stamp = max(self._trigger_stamp, stamp)
        super().receive(name, stamp, value)

    def _period_step(self) -> None:
        """The control-period timer (realtime, ``every_period``): once no synchronised step ran for 1.5 periods,
        step the core on every tick with what arrived since the last step (None for the rest), on the node's
        clock, stamped as the newest trigger input."""
        now = self._watch_now()
        if self._core is None or not self.open_outputs or self._trigger_stamp < 0:
            return  # before the first trigger the node waits (nothing to answer; 0 V is not a neutral at speed)
        if now - self._last_step_ns < 1.5 * STEP_NS:
            return  # the trigger came within jitter of its period: the synchronised step is the period's
        # stamped as the newest trigger (latest pairing keeps the IMU sample's stamp through the chain): a command
        # always answers a sample, the newest it has
        stamp = max(self._trigger_stamp, self._last_stamp)
        self._timer_stepping = True
        try:
            if not self._stamp_clock:  # one timer period since the last step (the synchronised dt otherwise)
                self._core.set_dt(CONTROL_PERIOD)
            outputs = self.compute(dict(self._received))
        finally:
            self._timer_stepping = False
        for topic_name, value in outputs:
            self.publish_output(topic_name, stamp, value)

    def input_health(self) -> tuple[int, str, dict[str, str]]:
        """(level, message, values) of the inputs now (edtsc_common.health): the stale or non-finite ones, and
        the integrator's fallback level."""
        if self._watchdog is None:
            return input_health(())
        stale = set(self._watchdog.stale(self._watch_now())) | self._non_finite
        unusable = tuple(name for name in self._watch_names if name in stale)
        fallback = getattr(self._core, "fallback", None)
        if fallback is None:
            return input_health(unusable)
        return input_health(unusable, int(fallback.level), fallback.level.name)

    def report_health(self) -> None:
        """The timer: publish ``<node>/inputs`` while it is not OK, and once when it is OK again."""
        if self._core is None or not self.open_outputs:
            return
        level, message, values = self.input_health()
        if level == OK and self._health_level == OK:
            return
        self._health_level = level
        self.publish_extra_status(f"{self.get_name()}/inputs", level, message, values)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if VOLTAGE.name in self._output_names and self._last_inputs:
            from edtsc_control.neutral import zero_torque_command  # only the integrator drives motors

            traction = self._last_inputs.get("traction")
            feedback = self._last_inputs.get("feedback")
            speed = traction.vehicle_speed if traction is not None else math.nan
            shafts = (feedback.speed_left, feedback.speed_right) if feedback is not None else None
            neutral = zero_torque_command(self._core.params, speed, shafts)
            neutral.run_token = self._core.run_token  # the plant applies only its run's commands
            self.publish_output(VOLTAGE.name, max(self._last_stamp, 0), neutral)
            if CURRENT.name in self._output_names:  # a torque-controlled inverter: zero current is zero torque
                self.publish_output(CURRENT.name, max(self._last_stamp, 0), MotorCurrent(left=0.0, right=0.0,
                                                                                       run_token=self._core.run_token))
        self.close_endpoints()
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._core = None
        self._last_inputs = {}
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close_endpoints()
        self._core = None
        return TransitionCallbackReturn.SUCCESS

    # --- parameters at run time ----------------------------------------------------------------------------------
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate a change against the core's typed parameters; a valid one takes effect on the next step."""
        changes = {p.name: p.value for p in parameters if p.name in self._values}
        if not changes:
            return SetParametersResult(successful=True)
        if set(changes) & set(NODE_KEYS) or set(changes) & set(START_UP_KEYS):
            return SetParametersResult(successful=False, reason=f"{', '.join(sorted(changes))}: set at start-up only")
        make_core = self._spec.core_factory()
        merged = {**self._pending_changes, **changes}  # several sets before one step: all of them
        try:
            values = self._config.with_values(merged, origin="ros2 param set").values_dict()
            after = make_core(values)  # the core's own checks: one line naming the key
        except EdtscError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        # the two pristine cores whose differences are the change (edtsc_common.retune), built here, outside a step
        before = self._pending[0] if self._pending is not None else make_core(self._values)
        self._pending_values, self._pending, self._pending_changes = values, (before, after), merged
        return SetParametersResult(successful=True)

    def _apply_pending_values(self) -> None:
        """Between two steps: the changed parameters into the running core, its state kept (an integral goes on,
        a filter keeps its memory, the RLS its theta and P): :func:`edtsc_common.retune.retune` copies exactly the
        attributes in which a core built on the new values differs from one built on the old. The core's measured
        step (set_dt) is then re-derived from the configured one, so every coefficient matches its ``dt``."""
        self._values, self._pending_values = self._pending_values, None
        self._config = self._config.with_values(self._values, origin="ros2 param set")
        (before, after), self._pending, self._pending_changes = self._pending, None, {}
        if self._core is not None:
            token = getattr(self._core, "run_token", None)
            retune(self._core, before, after)
            if token is not None:  # the plant checks the token the run started with (a new run.mode would change it)
                self._core.run_token = token
            self._core.set_dt(CONTROL_PERIOD)
            hook = getattr(self._core, "after_retune", None)
            if hook is not None:
                hook()
            self._apply_engagement()

    # --- the step ----------------------------------------------------------------------------------------------
    def compute(self, inputs: dict[str, Any], dt: float | None = None) -> list[tuple[str, Any]]:
        # a disabled previous-step input is not subscribed: the core gets None, as on the first step
        if self._pending_values is not None:
            self._apply_pending_values()
        if dt is not None:  # sync.policy latest: the cores integrate over the stamps' measured period
            self._core.set_dt(dt)
        self._last_inputs = inputs
        if self._every_period:
            now = self._watch_now()
            if not self._timer_stepping:  # the timer steps each period from 1.5 periods after the last trigger
                self._last_step_ns = now
            self._received = {}
            result = self._core.step(*(inputs.get(name) for name in self._arguments), now_ns=now)
        else:
            result = self._core.step(*(inputs.get(name) for name in self._arguments))
        if self._spec.status is not None:
            status = self._spec.status(self._core, result)
            if status is not None:
                self.set_status(*status)
        return list(zip(self._output_names, (result,) if self._single_output else result, strict=True))


def _finite(value: Any) -> bool:
    """Every float field of a contract dataclass finite (flags and counters are not checked).

    A plain loop over the slots, each read once: every message of every node passes here (the generator form
    with two reads per field was ~5 % of the composed stack's lockstep CPU)."""
    isfinite = math.isfinite
    for name in getattr(value, "__slots__", ()):
        x = getattr(value, name)
        if isinstance(x, float) and not isfinite(x):
            return False
    return True


def engage_descriptor(config) -> ParameterDescriptor:
    entry = config["command.engaged"]
    return ParameterDescriptor(name="command.engaged", description=f"[{entry.unit}] {entry.source}",
                               read_only=True)


def endpoint_options(values: Mapping[str, Any], spec: NodeSpec) -> dict[str, Any]:
    """QoS profile and synchroniser settings of a node from its parameters (config/car.yaml ``qos.*``,
    ``sync.*``; the SIL launcher sets lockstep + exact)."""
    max_age = values["sync.max_age"]
    if not (isinstance(max_age, (int, float)) and math.isfinite(max_age) and max_age > 0.0):
        raise ParameterError(f"sync.max_age: must be a number > 0, got {max_age!r}")
    if values["sync.policy"] not in POLICIES:
        raise ParameterError(f"sync.policy: must be one of {', '.join(POLICIES)}, got {values['sync.policy']!r}")
    return {"qos_profile": qos.profile_of(values), "sync_policy": values["sync.policy"],
            "trigger": spec.trigger, "max_age_ns": round(max_age * 1e9)}


def node_main(name: str) -> Callable[[list[str] | None], None]:
    """The ``main`` of the node called ``name`` in node_specs.NODES (a console-script entry point)."""
    spec = by_name(name)

    def main(args: list[str] | None = None) -> None:
        sys.exit(run_node(spec.executable, lambda: CoreNode(spec), args))

    return main

"""The topic contract: name, message type name and domain dataclass of every topic (ROS-free)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from edtsc_common import signals


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str  # ROS 2 type name, e.g. "edtsc_msgs/msg/WheelSpeeds"
    signal: type | None  # the edtsc_common.signals dataclass it carries, if any
    per_step: bool = True  # published exactly once per 5 ms control step


# The contract, one declaration per topic (a table: the lines repeat their shape on purpose).
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", None)
DRIVER = Topic("/driver/input", "edtsc_msgs/msg/DriverInput", signals.DriverInput)
IMU = Topic("/imu/data", "sensor_msgs/msg/Imu", signals.ImuReading)
WHEELS = Topic("/wheels/speed", "edtsc_msgs/msg/WheelSpeeds", signals.WheelSpeeds)
MOTOR_FEEDBACK = Topic("/motors/feedback", "edtsc_msgs/msg/MotorFeedback", signals.MotorFeedback)
VOLTAGE = Topic("/motors/voltage_command", "edtsc_msgs/msg/MotorVoltage", signals.MotorVoltage)
CURRENT = Topic("/motors/current_command", "edtsc_msgs/msg/MotorCurrent", signals.MotorCurrent)
TRACTION = Topic("/estimation/traction", "edtsc_msgs/msg/TractionEstimate", signals.TractionEstimate)
LATERAL = Topic("/estimation/lateral", "edtsc_msgs/msg/LateralEstimate", signals.LateralEstimate)
YAW = Topic("/control/yaw", "edtsc_msgs/msg/YawControl", signals.YawControl)
SLIP = Topic("/control/slip", "edtsc_msgs/msg/SlipControl", signals.SlipControl)
FIS = Topic("/control/fis", "edtsc_msgs/msg/FisOutput", signals.FisOutput)
GROUND_TRUTH = Topic("/sim/ground_truth", "edtsc_msgs/msg/VehicleState", signals.GroundTruth)
STEP_TIMING = Topic("/sim/step_timing", "edtsc_msgs/msg/StepTiming", signals.StepTiming)
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", None, per_step=False)

CONTRACT: tuple[Topic, ...] = (
    CLOCK, DRIVER, IMU, WHEELS, MOTOR_FEEDBACK, VOLTAGE, TRACTION, LATERAL, YAW, SLIP, FIS,
    GROUND_TRUTH, STEP_TIMING, DIAGNOSTICS,
)
# Topics of the contract that exist only with a parameter: the current set-points with command.interface current
# (config/car.yaml). Not in CONTRACT, so a voltage-interface run records, subscribes and matches exactly as before.
OPTIONAL: tuple[Topic, ...] = (CURRENT,)
ALL: tuple[Topic, ...] = (*CONTRACT, *OPTIONAL)
BY_NAME = {t.name: t for t in ALL}
INTERFACES = ("voltage", "current")  # command.interface


def command_interface(values) -> str:
    """``command.interface`` of flat parameter ``values`` (a Config's Entry or a plain value; voltage without
    it); any other value is an error naming the key."""
    from edtsc_common.errors import ParameterError

    value = values.get("command.interface", "voltage") if values is not None else "voltage"
    value = getattr(value, "value", value)
    if value not in INTERFACES:
        raise ParameterError(f"command.interface: must be one of {', '.join(INTERFACES)}, got {value!r}")
    return value


def contract(values=None) -> tuple[Topic, ...]:
    """The recorded topics of a run with parameter ``values``: CONTRACT, plus CURRENT (last) with
    ``command.interface: current``."""
    return (*CONTRACT, CURRENT) if command_interface(values) == "current" else CONTRACT


def command_topic(values=None) -> Topic:
    """The topic the plant (an inverter) takes its set-points from: VOLTAGE, or CURRENT with the current
    interface."""
    return CURRENT if command_interface(values) == "current" else VOLTAGE

# Control plumbing of the SIL run (not part of the recorded contract)
START = "/sim/start"  # std_msgs/UInt64, transient local: the launcher releases the plant once the graph is matched
DONE = "/sim/done"  # std_msgs/UInt64, transient local: the plant's number of completed steps at the end
RECORDED = "/sim/recorded"  # std_msgs/UInt64: steps the recorder holds on every per-step topic (flow control)


_message_classes: dict[str, type] = {}


def message_class(type_name: str) -> type:
    """``"edtsc_msgs/msg/WheelSpeeds"`` -> the generated Python class (imported on first use)."""
    cls = _message_classes.get(type_name)
    if cls is None:
        package, _, name = type_name.split("/")
        cls = getattr(importlib.import_module(f"{package}.msg"), name)
        _message_classes[type_name] = cls
    return cls

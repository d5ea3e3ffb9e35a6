"""Fault specifications (``edtsc sim --fault SPEC``) and the fault stage that applies them on the wire.

A fault is injected between nodes, never inside the core under test: the stage sits where a message leaves its
publisher (the in-process engine calls it between the cores; the ROS engine's relay does the same per topic) and
decides, per message, whether it is delivered, when, and with which values. Everything is a pure function of
the spec, the seed and the message's stamp, so a faulted lockstep run reproduces bit for bit.

Grammar (times and durations in seconds of sim time, from the run's start)::

    imu.dropout@T:D           no IMU message from T for D
    imu.nan@T:D               IMU values non-finite (NaN) from T for D
    imu.bias@T[:B]            yaw-rate bias step of B rad/s (default 0.05) from T on
    wheels.stuck@T:D[:W]      wheel W (0..3 = FL, FR, RL, RR; default 2) frozen at its value at T, for D
    wheels.loss@T:D:P         each wheel-speed message lost with probability P from T for D (seeded)
    feedback.delay@T:D:MS     motor feedback delivered MS milliseconds late from T for D
    driver.burst_loss@T:N     N consecutive driver-input messages lost from T
    node.kill@T:NAME          SIGKILL of node NAME at T (ROS engine only)
    foreign.command@T:D       a second publisher on the motor-command topic from T for D (:func:`foreign_command`)

A bad spec is a :class:`~edtsc_common.errors.FaultSpecError` naming the spec, one line.
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass

from edtsc_common.errors import FaultSpecError

__all__ = ["FAULT_KINDS", "Delivery", "FaultSpec", "FaultStage", "foreign_command", "foreign_command_active",
           "parse_fault"]

# kind -> (topic it acts on, names of its numeric arguments after T, how many of them are required)
FAULT_KINDS: dict[str, tuple[str, tuple[str, ...], int]] = {
    "imu.dropout": ("/imu/data", ("duration",), 1),
    "imu.nan": ("/imu/data", ("duration",), 1),
    "imu.bias": ("/imu/data", ("bias",), 0),
    "wheels.stuck": ("/wheels/speed", ("duration", "wheel"), 1),
    "wheels.loss": ("/wheels/speed", ("duration", "probability"), 2),
    "feedback.delay": ("/motors/feedback", ("duration", "delay_ms"), 2),
    "driver.burst_loss": ("/driver/input", ("count",), 1),
    "node.kill": ("", ("node",), 1),
    "foreign.command": ("/motors/voltage_command", ("duration",), 1),
}
_DEFAULTS = {"bias": 0.05, "wheel": 2.0, "duration": math.inf}
NODE_NAMES = ("torque_observer", "lateral_estimator", "yaw_controller", "slip_controller", "integrator")


@dataclass(frozen=True)
class FaultSpec:
    """One parsed fault: its kind, the topic it acts on, its start [s] and its arguments."""

    text: str
    kind: str
    topic: str
    start: float
    duration: float = math.inf  # [s]
    bias: float = 0.0  # [rad/s] imu.bias
    wheel: int = 2  # wheels.stuck: 0..3 = FL, FR, RL, RR
    probability: float = 0.0  # wheels.loss
    delay_ms: float = 0.0  # feedback.delay
    count: int = 0  # driver.burst_loss
    node: str = ""  # node.kill

    def active(self, step: int, dt: float) -> bool:
        """True while the fault acts at control step ``step`` of period ``dt`` [s]. Start and end are rounded to
        whole steps (T / dt, (T + D) / dt), so that a window holds the same steps whatever the float rounding of
        k dt (a burst loss counts messages, not time)."""
        first = round(self.start / dt)
        return first <= step and (math.isinf(self.duration) or step < first + round(self.duration / dt))


def _number(spec: str, name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(f"--fault {spec}: {name} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise FaultSpecError(f"--fault {spec}: {name} must be finite, got {text!r}")
    return value


def parse_fault(spec: str) -> FaultSpec:
    """Parse one ``KIND@T[:ARG...]`` spec (module docstring)."""
    kind, at, rest = spec.partition("@")
    if kind not in FAULT_KINDS:
        raise FaultSpecError(f"--fault {spec}: unknown fault '{kind}' (known: {', '.join(FAULT_KINDS)})")
    if not at or not rest:
        raise FaultSpecError(f"--fault {spec}: expected {kind}@T[:ARG...]")
    topic, names, required = FAULT_KINDS[kind]
    fields = rest.split(":")
    start = _number(spec, "T", fields[0])
    if start < 0.0:
        raise FaultSpecError(f"--fault {spec}: T must be >= 0, got {start}")
    args = fields[1:]
    if not required <= len(args) <= len(names):
        raise FaultSpecError(f"--fault {spec}: {kind} takes {required}..{len(names)} argument(s) after T "
                             f"({', '.join(names)}), got {len(args)}")
    values: dict[str, object] = {}
    for name, text in zip(names, args, strict=False):
        values[name] = text if name == "node" else _number(spec, name, text)
    for name in names:
        values.setdefault(name, _DEFAULTS.get(name, 0.0))
    return FaultSpec(text=spec, kind=kind, topic=topic, start=start, **_checked(spec, values))


def _checked(spec: str, values: dict[str, object]) -> dict[str, object]:
    out = dict(values)
    if "duration" in out and not out["duration"] > 0.0:
        raise FaultSpecError(f"--fault {spec}: D must be > 0, got {out['duration']}")
    if "wheel" in out:
        wheel = out["wheel"]
        if wheel not in (0.0, 1.0, 2.0, 3.0):
            raise FaultSpecError(f"--fault {spec}: wheel must be 0, 1, 2 or 3 (FL, FR, RL, RR), got {wheel}")
        out["wheel"] = int(wheel)
    if "probability" in out and not 0.0 <= out["probability"] <= 1.0:
        raise FaultSpecError(f"--fault {spec}: P must be in [0, 1], got {out['probability']}")
    if "delay_ms" in out and not out["delay_ms"] > 0.0:
        raise FaultSpecError(f"--fault {spec}: MS must be > 0, got {out['delay_ms']}")
    if "count" in out:
        count = out["count"]
        if not (count >= 1 and float(count).is_integer()):
            raise FaultSpecError(f"--fault {spec}: N must be a whole number >= 1, got {count}")
        out["count"] = int(count)
    if "node" in out and out["node"] not in NODE_NAMES:
        raise FaultSpecError(f"--fault {spec}: NAME must be one of {', '.join(NODE_NAMES)}, got {out['node']!r}")
    return out


@dataclass(frozen=True)
class Delivery:
    """What a subscriber receives at a step: the value and the step its stamp belongs to (older when delayed)."""

    value: object
    stamp_step: int


class FaultStage:
    """Applies the wire faults of one run to the messages of each topic, step by step (pure, seeded).

    Parameters
    ----------
    faults : sequence of FaultSpec
        The run's faults; ``node.kill`` and ``foreign.command`` are not wire transforms (the engine acts on them)
        and are ignored here.
    seed : int
        Seed of the random losses (``wheels.loss``): loss at step k is drawn from a generator seeded by
        (seed, fault, k), so a run reproduces whatever else changes.
    dt : float
        Control period [s]: step k is at t = k dt.

    Attributes
    ----------
    lost : dict of str to int
        Messages withheld per topic so far (dropped, lost or still delayed).
    foreign : tuple of FaultSpec
        The ``foreign.command`` faults (the engine publishes :func:`foreign_command` while one is active).
    """

    _WIRE_KINDS = ("imu.dropout", "imu.nan", "imu.bias", "wheels.stuck", "wheels.loss", "feedback.delay",
                   "driver.burst_loss")

    def __init__(self, faults, *, seed: int, dt: float) -> None:
        self._faults: dict[str, list[FaultSpec]] = {}
        # not a transform of the wire: a second publisher the engine adds (foreign_command)
        self.foreign = tuple(fault for fault in faults if fault.kind == "foreign.command")
        for fault in faults:
            if fault.kind in self._WIRE_KINDS:
                self._faults.setdefault(fault.topic, []).append(fault)
        self._seed = seed
        self._dt = dt
        self._frozen: dict[int, float] = {}  # wheels.stuck: index of the fault -> frozen value
        self._bursts: dict[int, int] = {}  # driver.burst_loss: index -> messages still to lose
        self._delayed: dict[int, dict[int, Delivery]] = {}  # feedback.delay: index -> step -> delivery
        self.lost: dict[str, int] = {}

    def topics(self) -> tuple[str, ...]:
        """The topics this stage changes."""
        return tuple(self._faults)

    def deliver(self, topic: str, step: int, value: object) -> Delivery | None:
        """What the subscribers of ``topic`` receive at ``step`` for the published ``value`` (None: nothing)."""
        delivery: Delivery | None = Delivery(value, step)
        for fault in self._faults.get(topic, ()):
            if delivery is None:
                break
            delivery = self._apply(fault, step, delivery)
        if delivery is None:
            self.lost[topic] = self.lost.get(topic, 0) + 1
        return delivery

    def _apply(self, fault: FaultSpec, step: int, delivery: Delivery) -> Delivery | None:
        key = id(fault)
        if fault.kind == "driver.burst_loss":
            return self._burst(fault, key, step, delivery)
        if fault.kind == "feedback.delay":
            return self._delay(fault, key, step, delivery)
        if not fault.active(step, self._dt):
            self._frozen.pop(key, None)
            return delivery
        if fault.kind == "imu.dropout":
            return None
        if fault.kind == "wheels.loss":
            return None if _draw(self._seed, fault.text, step) < fault.probability else delivery
        return Delivery(self._transform(fault, key, delivery.value), delivery.stamp_step)

    def _transform(self, fault: FaultSpec, key: int, value: object) -> object:
        if fault.kind == "imu.nan":
            return dataclasses.replace(value, **{f.name: math.nan for f in dataclasses.fields(value)})
        if fault.kind == "imu.bias":
            return dataclasses.replace(value, yaw_rate=value.yaw_rate + fault.bias)
        name = dataclasses.fields(value)[fault.wheel].name  # wheels.stuck: FL, FR, RL, RR field order
        frozen = self._frozen.setdefault(key, getattr(value, name))
        return dataclasses.replace(value, **{name: frozen})

    def _burst(self, fault: FaultSpec, key: int, step: int, delivery: Delivery) -> Delivery | None:
        if not fault.active(step, self._dt):
            return delivery
        remaining = self._bursts.setdefault(key, fault.count)
        if remaining == 0:
            return delivery
        self._bursts[key] = remaining - 1
        return None

    def _delay(self, fault: FaultSpec, key: int, step: int, delivery: Delivery) -> Delivery | None:
        """While active, step k delivers the message of step k - lag (none for the first lag steps); when the
        fault ends the backlog is superseded by the fresh message and dropped."""
        queue = self._delayed.setdefault(key, {})
        if not fault.active(step, self._dt):
            queue.clear()
            return delivery
        queue[step] = delivery
        lag = max(1, round(fault.delay_ms * 1e-3 / self._dt))
        return queue.pop(step - lag, None)


def _draw(seed: int, fault: str, step: int) -> float:
    """A uniform [0, 1) number fixed by (seed, fault, step): random.Random seeds from a string via SHA-512."""
    return random.Random(f"{seed}:{fault}:{step}").random()


def foreign_command(supply_voltage: float, run_token: int = 0) -> tuple[float, float, int]:
    """What the foreign publisher of ``foreign.command`` sends every control period: (left [V], right [V], token).

    A hostile command, chosen so that a plant applying it could not go unnoticed: 0 V on the left motor (at speed,
    regenerative braking at the inverter's current limit) and the full supply on the right (driving at it), the
    largest yaw moment the motors can make, with no run token (``run_token`` 0, the default: a publisher that
    knows nothing of tokens, e.g. ``ros2 topic pub``) or a wrong one. Shared by the in-process engine
    (api/faulted.py) and the ROS process (edtsc_bringup/foreign_publisher.py).
    """
    return 0.0, float(supply_voltage), int(run_token)


def foreign_command_active(faults, step: int, dt: float) -> bool:
    """True if a ``foreign.command`` fault of ``faults`` publishes at control step ``step``."""
    return any(f.kind == "foreign.command" and f.active(step, dt) for f in faults)

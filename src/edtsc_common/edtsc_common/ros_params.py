"""The thin bridge between ROS parameters and the typed parameter objects (rclpy-aware, as ros_node.py is).

A node declares every dotted key of its subsystems with the config/ default as the default value, so that
``ros2 run pkg node`` works bare and ``--ros-args --params-file`` (or ``-p key:=value``) overrides any key.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from edtsc_common.config import Config, Entry, load_config
from edtsc_common.errors import ParameterError
from edtsc_common.params import KeyRecorder

# Typed by the config, not by ROS: an int given for a float key is accepted and coerced, and a wrong value gets
# the project's one-line error naming the key instead of rclpy's type exception.
_ANY_TYPE = ParameterDescriptor(dynamic_typing=True)


def _ros_default(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    return value


def declare_config_parameters(
    node: Any, prefixes: Iterable[str] | None = None, *, config: Config | None = None
) -> dict[str, Any]:
    """Declare ``scenario.name`` and every key under ``prefixes`` (default: all keys of config/); return the
    dotted key -> value mapping as ROS resolved it (params files and ``-p`` overrides applied).

    Every node carries the whole parameter set by default, so one parameter file configures the whole graph
    and no node can miss a value its core needs. The scenario is resolved first: it changes other defaults.
    """
    scenario = node.declare_parameter("scenario.name", "dlc100").value
    base = config or load_config(scenario=scenario)
    values: dict[str, Any] = {"scenario.name": scenario}
    selected = base.subset(prefixes) if prefixes is not None else dict(base)
    for key, entry in selected.items():
        if key == "scenario.name":
            continue
        values[key] = node.declare_parameter(key, _ros_default(entry.value), _ANY_TYPE).value
    resolved = {k: v for k, v in values.items() if k != "scenario.name"}
    return base.with_values(resolved, origin="ROS parameters").values_dict()


# --- managed-node parameters: only the keys a core reads, each with a descriptor --------------------------------
_FLOAT_MAX = sys.float_info.max
READ_ONLY_PREFIXES = ("vehicle.",)  # the car's geometry: set at launch from its parameter file, never at run time


def used_keys(make_core: Callable[[Mapping[str, Any]], Any], values: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    """The dotted keys ``make_core`` reads from ``values``, each with its ParamGroup field spec (unit, range)."""
    recorder = KeyRecorder(values)
    make_core(recorder)
    return dict(recorder.used)


def parameter_descriptor(key: str, entry: Entry, meta: Mapping[str, Any]) -> ParameterDescriptor:
    """A ``ParameterDescriptor`` for one key: its unit and source as the description, the spec's range, and
    read_only for the vehicle geometry (:data:`READ_ONLY_PREFIXES`).

    ROS ranges are inclusive; an exclusive bound of the spec (``gt``, ``lt``) is given as the next float inside
    it, and the set-parameters callback checks the spec itself anyway. Typing stays dynamic (an int given for a
    float key is coerced and a wrong type gets the project's one-line error naming the key).
    """
    descriptor = ParameterDescriptor(
        name=key, dynamic_typing=True, read_only=key.startswith(READ_ONLY_PREFIXES),
        description=f"[{entry.unit}] {entry.source}")
    low = _bound(meta, "ge", "gt", math.inf)
    high = _bound(meta, "le", "lt", -math.inf)
    if (low is not None or high is not None) and isinstance(entry.value, (int, float)) \
            and not isinstance(entry.value, bool):
        if isinstance(entry.value, int):
            descriptor.integer_range = [IntegerRange(
                from_value=math.ceil(low) if low is not None else -(2**63),
                to_value=math.floor(high) if high is not None else 2**63 - 1, step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=low if low is not None else -_FLOAT_MAX,
                to_value=high if high is not None else _FLOAT_MAX, step=0.0)]
    return descriptor


def _bound(meta: Mapping[str, Any], inclusive: str, exclusive: str, toward: float) -> float | None:
    if meta.get(inclusive) is not None:
        return float(meta[inclusive])
    if meta.get(exclusive) is not None:
        return math.nextafter(float(meta[exclusive]), toward)
    return None


def _refusal(exc: Exception, descriptor: ParameterDescriptor) -> str:
    """Why rclpy refused a declared value, in the project's words: its range from the descriptor, or rclpy's."""
    ranges = [*descriptor.floating_point_range, *descriptor.integer_range]
    given = re.search(r"value \((.*?)\) for parameter", str(exc))  # rclpy's text: 'Invalid parameter value (V) ...'
    if isinstance(exc, InvalidParameterValueException) and ranges and given:
        low, high = (f"{v:g}" if abs(v) < 1e308 else ("inf" if v > 0 else "-inf")
                     for v in (ranges[0].from_value, ranges[0].to_value))
        return f"must be within [{low}, {high}], got {given.group(1)}"
    return str(exc)


def declare_core_parameters(node: Any, make_core: Callable[[Mapping[str, Any]], Any], *,
                            extra_keys: Iterable[str] = ()) -> tuple[Config, dict[str, Any]]:
    """Declare ``scenario.name``, the keys ``make_core`` reads and ``extra_keys`` (the node's own settings),
    each with :func:`parameter_descriptor`; return the full config and the dotted key -> value mapping as ROS
    resolved it (params files and ``-p`` overrides applied; keys the core does not read keep config/'s value)."""
    scenario = node.declare_parameter("scenario.name", "dlc100").value
    base = load_config(scenario=scenario)
    specs = used_keys(make_core, base.values_dict())
    specs.pop("scenario.name", None)  # declared above (the integrator's run token reads it: command_token.py)
    for key in extra_keys:
        specs.setdefault(key, {})
    resolved: dict[str, Any] = {}
    for key in sorted(specs):
        entry = base[key]
        descriptor = parameter_descriptor(key, entry, specs[key])
        try:
            resolved[key] = node.declare_parameter(key, _ros_default(entry.value), descriptor).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            # a -p or params-file value outside the descriptor's range or of the wrong type: rclpy raises at
            # declaration, before the core's own check; the same one-line error naming the key (exit code 2)
            raise ParameterError(f"{key}: {_refusal(exc, descriptor)}") from None
    config = base.with_values(resolved, origin="ROS parameters")
    return config, config.values_dict()

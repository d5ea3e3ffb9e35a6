"""Building the control cores from one parameter set (a Config or a dotted-key -> value mapping).

The one place the ROS nodes and the in-process engine construct them, so both run identical cores. The
integrator's mode is the run setting ``run.mode`` (config/run.yaml).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from edtsc_common.command_token import run_token
from edtsc_common.errors import ParameterError
from edtsc_common.run import CONTROL_PERIOD, MODES
from edtsc_common.topics import command_interface
from edtsc_control.fallback import FallbackParams
from edtsc_control.integrator import VoltageIntegrator
from edtsc_control.params import ControlParams
from edtsc_control.slip_controller import SlipController
from edtsc_control.yaw_controller import YawController


def make_yaw_controller(values: Mapping[str, Any]) -> YawController:
    return YawController(ControlParams.from_values(values), dt=CONTROL_PERIOD)


def make_slip_controller(values: Mapping[str, Any]) -> SlipController:
    return SlipController(ControlParams.from_values(values), dt=CONTROL_PERIOD)


def make_voltage_integrator(values: Mapping[str, Any]) -> VoltageIntegrator:
    if "run.mode" not in values:
        raise ParameterError("run.mode: missing")
    mode = values["run.mode"]
    mode = getattr(mode, "value", mode)  # a Config maps keys to Entry objects
    if mode not in MODES:
        raise ParameterError(f"run.mode: must be one of {', '.join(MODES)}, got {mode!r}")
    return VoltageIntegrator(ControlParams.from_values(values), mode=mode, dt=CONTROL_PERIOD,
                             fallback=FallbackParams.from_values(values, prefix="fallback"), watch_wheels=True,
                             run_token=run_token(values), interface=command_interface(values))

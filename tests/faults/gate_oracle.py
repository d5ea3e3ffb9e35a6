"""An independent check of the command gate's limits (docs/COMMAND_GATE.md section 3) on a recorded run.

Not the gate itself: the limits are recomputed from their definitions and the bag's own records, and the
integrator's commands are checked against them. What the integrator saw is rebuilt from the bag: the plant's
/motors/feedback and /driver/input as the fault stage delivered them (edtsc_common.faults.FaultStage, the wire
model, applied to the recorded messages in step order), a missing message holding the last one delivered; the
traction estimate as recorded (the torque observer's output is not on the faulted wire), held likewise.

Per step k and motor i, with V the integrator's command (the messages carrying the run's token), in the gate's
order of precedence (a later limit wins where two disagree):

3. the current window, always: K_b omega_m - R I_max - tol <= V <= K_b omega_m + R I_max + tol, omega_m the
   delivered shaft speed, then |V| <= V_supply + tol;
2. the slew limit: |V_k - V_k-1| <= dV_max + tol, unless V sits on an edge of the current window or the supply;
1. the correction bound, while the driver input is usable (delivered at k or k-1, within the integrator's
   7.5 ms input timeout, and finite): |V - V_diff| <= Z(v) I_corr(v) + tol, with V_diff = V_cmd (1 -+ t tan(delta)
   / (2L)) (eq. 44 in REP 103 signs, |delta| clipped to integrator.max_steering_angle), Z(v) = R + K_b K_t |v| /
   (C_x G^2 r^2), I_corr(v) linear in gate.correction_current_limits over gate.correction_current_speeds (held
   beyond the ends), v the traction estimate's speed; unless V sits on the slew or the window edge.

tol = 1e-9 V: the gate and this check compute the same bounds in a different order of float operations
(a few ulps of 300 V are ~1e-13 V); far below any physical effect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from edtsc_bringup.bagio import read_messages
from edtsc_common import topics
from edtsc_common.command_token import run_token
from edtsc_common.faults import FaultStage
from edtsc_common.run import CONTROL_PERIOD, STEP_NS
from edtsc_control.params import ControlParams

TOLERANCE = 1e-9  # [V]
DRIVER_FRESH_STEPS = 1  # a driver input delivered at k - 1 is 5 ms old at k: within the 7.5 ms input timeout


@dataclass
class GateAudit:
    """Per-limit counts of one run: steps checked, steps on the limit's edge, and every violation found."""

    checked: dict[str, int] = field(default_factory=lambda: {"window": 0, "slew": 0, "correction": 0})
    on_edge: dict[str, int] = field(default_factory=lambda: {"window": 0, "slew": 0, "correction": 0})
    violations: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class GateInputs:
    """What the integrator's gate saw at each step k, as arrays of n steps (NaN where nothing was usable)."""

    commands: np.ndarray  # (n, 2) [V] the integrator's command
    shaft_speed: np.ndarray  # (n, 2) [rad/s] omega_m delivered (held)
    differential: np.ndarray  # (n, 2) [V] V_diff of a usable driver input, NaN otherwise
    speed: np.ndarray  # (n,) [m/s] v of the correction schedule


def audit(inputs: GateInputs, values) -> GateAudit:
    """Check every command of ``inputs`` against the gate's limits recomputed from ``values`` (config keys)."""
    p = ControlParams.from_values(values)
    motor, gate = p.motor, p.gate
    k_b, window, supply, slew = motor.back_emf_mechanical, motor.resistance * motor.max_current, \
        motor.supply_voltage, gate.max_voltage_step
    slip_term = motor.back_emf_mechanical * motor.torque_constant / (
        p.integrator.longitudinal_slip_stiffness * motor.gear_ratio**2 * p.vehicle.wheel_radius**2)
    out = GateAudit()
    v = inputs.commands
    for k in range(len(v)):
        for i in (0, 1):
            low = max(k_b * inputs.shaft_speed[k, i] - window, -supply)
            high = min(k_b * inputs.shaft_speed[k, i] + window, supply)
            at_window = abs(v[k, i] - low) <= TOLERANCE or abs(v[k, i] - high) <= TOLERANCE
            _check(out, "window", k, i, low - TOLERANCE <= v[k, i] <= high + TOLERANCE, at_window,
                   f"{v[k, i]:.9f} V outside [{low:.9f}, {high:.9f}]")
            at_slew = False
            if k > 0:
                step = abs(v[k, i] - v[k - 1, i])
                at_slew = abs(step - slew) <= TOLERANCE
                _check(out, "slew", k, i, step <= slew + TOLERANCE or at_window, at_slew,
                       f"step {step:.9f} V > {slew} V")
            if math.isfinite(inputs.differential[k, i]):
                z = motor.resistance + slip_term * abs(inputs.speed[k])
                bound = z * float(np.interp(abs(inputs.speed[k]), gate.correction_current_speeds,
                                            gate.correction_current_limits))
                moved = abs(v[k, i] - inputs.differential[k, i])
                _check(out, "correction", k, i, moved <= bound + TOLERANCE or at_slew or at_window,
                       abs(moved - bound) <= TOLERANCE, f"correction {moved:.9f} V > {bound:.9f} V")
    return out


def _check(out: GateAudit, limit: str, k: int, motor: int, ok: bool, on_edge: bool, what: str) -> None:
    out.checked[limit] += 1
    out.on_edge[limit] += on_edge
    if not ok:
        out.violations.append(f"step {k} motor {'LR'[motor]}: {limit}: {what}")


def gate_inputs(bag: Path, values, faults) -> GateInputs:
    """:class:`GateInputs` of a recorded run (module docstring): ``values`` its config keys, ``faults`` its
    parsed fault specs."""
    names = (topics.VOLTAGE.name, topics.MOTOR_FEEDBACK.name, topics.DRIVER.name, topics.TRACTION.name)
    messages = read_messages(bag, names)
    token = run_token(values)
    commands = {t // STEP_NS: m for t, m in messages[topics.VOLTAGE.name] if m.run_token == token}
    n = len(commands)
    assert sorted(commands) == list(range(n)), "the integrator publishes one command every period"
    feedback = {t // STEP_NS: m for t, m in messages[topics.MOTOR_FEEDBACK.name]}
    driver = {t // STEP_NS: m for t, m in messages[topics.DRIVER.name]}
    traction = {t // STEP_NS: m for t, m in messages[topics.TRACTION.name]}
    stage = FaultStage(faults, seed=int(values["run.seed"]), dt=CONTROL_PERIOD)
    p = ControlParams.from_values(values)
    no_slip = 1.0 / (p.vehicle.wheel_radius * p.motor.gear_ratio)  # [rad/m] shaft speed per m/s of no-slip speed
    out = GateInputs(commands=np.array([(commands[k].left, commands[k].right) for k in range(n)]),
                     shaft_speed=np.full((n, 2), math.nan), differential=np.full((n, 2), math.nan),
                     speed=np.full(n, math.nan))
    held_feedback = held_driver = held_traction = None
    driver_step = -10
    for k in range(n):
        delivered = stage.deliver(topics.MOTOR_FEEDBACK.name, k, feedback[k])
        held_feedback = delivered.value if delivered is not None else held_feedback
        delivered = stage.deliver(topics.DRIVER.name, k, driver[k])
        if delivered is not None:
            held_driver, driver_step = delivered.value, k
        held_traction = traction.get(k, held_traction)
        speed = held_traction.vehicle_speed if held_traction is not None else math.nan
        if held_feedback is None:
            out.shaft_speed[k] = speed * no_slip
        else:
            out.shaft_speed[k] = (held_feedback.speed_left, held_feedback.speed_right)
            if not math.isfinite(speed):
                speed = 0.5 * (held_feedback.speed_left + held_feedback.speed_right) / no_slip
        out.speed[k] = speed
        if held_driver is not None and k - driver_step <= DRIVER_FRESH_STEPS:
            out.differential[k] = _differential(held_driver, p)
    return out


def _differential(driver, p: ControlParams) -> tuple[float, float]:
    """V_diff (left, right) [V], eq. 44 in REP 103 signs (edtsc_control/differential.py's docstring)."""
    delta = min(max(driver.steering_angle, -p.integrator.max_steering_angle), p.integrator.max_steering_angle)
    ratio = p.vehicle.track_width * math.tan(delta) / (2.0 * p.vehicle.wheelbase)
    return driver.voltage_demand * (1.0 - ratio), driver.voltage_demand * (1.0 + ratio)

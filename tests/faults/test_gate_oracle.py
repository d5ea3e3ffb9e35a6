"""The independent gate check of the fault matrix (gate_oracle.py) against synthetic commands that break each
limit, and against the real gate on a run where its current window binds (split_mu's launch)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from gate_oracle import GateInputs, audit, gate_inputs

from edtsc_bringup.api.engine import run_inprocess
from edtsc_bringup.api.sim import run_config
from edtsc_bringup.bagio import read_messages
from edtsc_common import topics
from edtsc_common.config import load_config
from edtsc_control.params import ControlParams

VALUES = load_config().values_dict()
P = ControlParams.from_values(VALUES)
K_B, WINDOW = P.motor.back_emf_mechanical, P.motor.resistance * P.motor.max_current
SPEED = 10.0  # [m/s]: I_corr = 150 A there (gate.correction_current_*)
Z = P.motor.resistance + P.motor.back_emf_mechanical * P.motor.torque_constant * SPEED / (
    P.integrator.longitudinal_slip_stiffness * P.motor.gear_ratio**2 * P.vehicle.wheel_radius**2)
BOUND = Z * 150.0  # [V]


def _inputs(commands, shaft, differential) -> GateInputs:
    n = len(commands)
    return GateInputs(commands=np.array(commands, float), shaft_speed=np.array(shaft, float),
                      differential=np.array(differential, float), speed=np.full(n, SPEED))


def test_commands_inside_every_limit_pass() -> None:
    v = 100.0
    w = v / K_B
    result = audit(_inputs([(v, v)] * 3, [(w, w)] * 3, [(v, v)] * 3), VALUES)
    assert result.violations == [] and result.checked == {"window": 6, "slew": 4, "correction": 6}


def test_a_command_outside_the_current_window_is_found() -> None:
    v, w = 100.0, 100.0 / K_B
    commands = [(v, v), (v + WINDOW + 0.01, v)]  # 0.01 V beyond K_b omega + R I_max
    result = audit(_inputs(commands, [(w, w)] * 2, [(v, v)] * 2), VALUES)
    assert [x.split(":")[0] for x in result.violations] == ["step 1 motor L"]
    assert "window" in result.violations[0]


def test_a_step_beyond_the_slew_limit_is_found_unless_the_window_forced_it() -> None:
    v = 100.0
    jump = P.gate.max_voltage_step + 10.0  # the shafts' back-EMF jumps 30 V in one step
    shaft = [(v / K_B, v / K_B), ((v + jump) / K_B, (v + jump) / K_B)]
    free = audit(_inputs([(v, v), (v + jump, v + jump)], shaft, [(np.nan, np.nan)] * 2), VALUES)
    assert len(free.violations) == 2 and all("slew" in x for x in free.violations)  # mid-window: the gate slews
    edge = v + jump - WINDOW  # where the gate ends: slewed to v + 20, then the window's lower edge wins
    forced = audit(_inputs([(v, v), (edge, edge)], shaft, [(np.nan, np.nan)] * 2), VALUES)
    assert forced.violations == [] and forced.on_edge["window"] == 2


def test_a_correction_beyond_its_bound_is_found() -> None:
    v_diff = 100.0
    v = v_diff + BOUND + 0.5  # inside the window (centred on it) and the slew limit, 0.5 V beyond the bound
    result = audit(_inputs([(v, v_diff)] * 2, [(v / K_B, v_diff / K_B)] * 2, [(v_diff, v_diff)] * 2), VALUES)
    assert len(result.violations) == 2 and all("correction" in x and "motor L" in x for x in result.violations)


def test_the_gate_keeps_its_limits_where_they_bind(tmp_path: Path) -> None:
    # split_mu's full-throttle launch (seed 4): the slip PID cuts the spinning wheel below its back-EMF and the
    # current window binds (docs/COMMAND_GATE.md section 4)
    config = run_config(scenario="split_mu", mode="fis", duration=1.0, seed=4)
    result = run_inprocess(config, out=tmp_path / "split_mu")
    values = config.values_dict()
    found = audit(gate_inputs(result.bag, values, ()), values)
    assert found.violations == []
    bits = [m.gate_limits for _t, m in read_messages(result.bag, [topics.FIS.name])[topics.FIS.name]]
    window_bound = sum(bool(b & 16) + bool(b & 32) for b in bits)  # the gate's own report, compared, not trusted
    assert found.on_edge["window"] == window_bound > 100

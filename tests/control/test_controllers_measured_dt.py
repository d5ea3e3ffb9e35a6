"""The controllers step over a measured period (``set_dt``, ``sync.policy latest``): with steps of 4 ms and 6 ms
alternately (a car's jittered stamps), each integral equals its continuous value over the true time, which the
configured 5 ms per step would miss by the timing error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_slip_controller import KD, KI, with_slip
from test_slip_controller import step as slip_step
from test_yaw_controller import PARAMS as YAW_PARAMS
from test_yaw_controller import step as yaw_step

from edtsc_common.signals import YawControl
from edtsc_control.integrator import VoltageIntegrator
from edtsc_control.params import ControlParams
from edtsc_control.slip_controller import SlipController
from edtsc_control.yaw_controller import YawController

JITTER = (0.004, 0.006)  # [s], mean 5 ms
N = 101  # steps: an odd count, so the time differs from N x 5 ms (by 1 ms) and a fixed step would be caught


def _steps(n: int = N) -> list[float]:
    return [JITTER[k % 2] for k in range(n)]


def test_yaw_pi_integral_of_a_constant_error_is_the_error_times_the_true_time():
    """gamma_err = 0.01 rad/s, straight at 20 m/s: S = e t (backward Euler of a constant is exact), and N_z
    carries -K_i S of it."""
    controller = YawController(YAW_PARAMS)
    error, elapsed = 0.01, 0.0
    for dt in _steps():
        controller.set_dt(dt)
        elapsed += dt
        out = yaw_step(controller, speed=20.0, delta=0.0, gamma=error)
    assert out.yaw_rate_error == pytest.approx(error, rel=1e-12)
    assert controller.integral == pytest.approx(error * elapsed, rel=1e-12)
    assert abs(elapsed - N * 0.005) > 5e-4  # the configured step would be off by a whole millisecond
    ki = YAW_PARAMS.yaw_controller.integral_gain
    fixed = YawController(YAW_PARAMS)
    first = yaw_step(fixed, speed=20.0, delta=0.0, gamma=error).yaw_moment  # S = e dt after one 5 ms step
    assert out.yaw_moment - first == pytest.approx(-ki * error * (elapsed - 0.005), rel=1e-9)


def test_slip_pid_integral_and_derivative_over_jittered_steps():
    """I = K_i e t over the true time; the backward-Euler derivative filter integrates a slip step of d to
    sum(D_k dt_k) = -K_d d exactly whatever the steps (telescoping)."""
    controller = SlipController(with_slip(proportional_gain=0.0, derivative_gain=0.0, max_voltage_correction=100.0))
    elapsed = 0.0
    for dt in _steps():
        controller.set_dt(dt)
        elapsed += dt
        out = slip_step(controller, 0.2)
    error = controller.left.reference - 0.2
    assert out.voltage_correction_left == pytest.approx(KI * error * elapsed, rel=1e-12)
    controller = SlipController(with_slip(proportional_gain=0.0, integral_gain=0.0, max_voltage_correction=100.0))
    slip_step(controller, 0.12)
    total = 0.0
    for dt in _steps(600):
        controller.set_dt(dt)
        total += slip_step(controller, 0.27).voltage_correction_left * dt
    assert total == pytest.approx(-KD * 0.15, rel=1e-9)


def test_fis_yaw_integral_over_jittered_steps():
    """The FIS input shaping's S (issue 12): e_FIS = e (1 + k_I t) over the true time (a pure integral: no leak)."""
    default = ControlParams.default()
    params = dataclasses.replace(default, fis=dataclasses.replace(
        default.fis, yaw_integral_gain=8.0, yaw_error_filter_time_constant=0.0, reference_feedforward_time=0.0,
        yaw_integral_leak_time=0.0))
    shaped = VoltageIntegrator(params, mode="fis")
    yaw = YawControl(yaw_rate_reference=0.2, yaw_rate_error=0.004, yaw_moment=0.0)
    elapsed = 0.0
    for dt in _steps():
        shaped.set_dt(dt)
        elapsed += dt
        value = shaped.shaped_yaw_rate_error(yaw, 20.0)
    scale = shaped.schedule(20.0)
    assert value == pytest.approx(scale * 0.004 * (1.0 + 8.0 * elapsed), rel=1e-12)


@pytest.mark.parametrize("dt", [0.004, 0.006])
def test_the_gate_slew_limit_is_a_rate(dt):
    """``gate.max_voltage_step`` is per configured period: a step of dt may move by dt / 5 ms of it."""
    default = ControlParams.default()
    # a slew bound well inside the inverter's current window R I_max, so that the slew is the limit that binds
    params = dataclasses.replace(default, gate=dataclasses.replace(default.gate, max_voltage_step=0.5))
    integrator = VoltageIntegrator(params, mode="off")
    gate = integrator.gate
    limit = gate.limits.max_voltage_step
    motor = (100.0, 100.0)  # [rad/s]; back-EMF K_b omega_m, the current window around it
    neutral = tuple(gate.limits.back_emf_constant * w for w in motor)
    gate.step(neutral, neutral, motor, speed=10.0, volts_per_ampere=1.0)
    integrator.set_dt(dt)
    wanted = (neutral[0] + 2 * limit, neutral[1] - 2 * limit)
    (left, right), flags = gate.step(wanted, wanted, motor, speed=10.0, volts_per_ampere=1.0)
    assert flags.slew == (True, True)
    assert np.allclose((left - neutral[0], neutral[1] - right), limit * dt / 0.005, rtol=1e-12)
    integrator.set_dt(0.005)
    assert gate._max_step == limit  # the configured bound exactly

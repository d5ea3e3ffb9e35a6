"""The estimators step over a measured period (``set_dt``, ``sync.policy latest``): with samples 4 ms and 6 ms
apart, alternately (a car's jittered stamps, mean 5 ms), each integrates with the true step and matches the
continuous solution as the uniform 5 ms run does; ignoring the jitter (the configured 5 ms every step) does not.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from estimator_bicycle_model import IZ, LF, LR, M, simulate, slalom

from edtsc_common.signals import DriverInput, ImuReading, MotorFeedback, WheelSpeeds
from edtsc_estimators.filters import FirstOrderLowPass
from edtsc_estimators.lateral import BodySlipObserver, LateralEstimator
from edtsc_estimators.slip_estimator import VehicleSpeedObserver
from edtsc_estimators.torque_observer import TorqueObserver

DT = 0.005
JITTER = (0.004, 0.006)  # [s] the alternating steps, mean DT


def _times(n: int) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum([JITTER[k % 2] for k in range(n - 1)])))


@pytest.mark.parametrize("cutoff", [20.0, 100.0])
def test_low_pass_over_jittered_steps_follows_the_continuous_filter(cutoff):
    """u = sin(2 pi 3 t) from rest: y(t) of w / (s + w) in closed form. Tustin over each step's own width is
    second order, error < 0.2 % of the amplitude; on a fixed 5 ms it drifts by the 1 ms timing error (> 1 %)."""
    w, f = cutoff, 3.0
    t = _times(400)
    a = 2 * math.pi * f
    exact = w / (w * w + a * a) * (w * np.sin(a * t) - a * np.cos(a * t) + a * np.exp(-w * t))
    for measured in (True, False):
        lp = FirstOrderLowPass(cutoff=w, dt=DT)
        lp.reset(0.0)
        out = [0.0]
        for k in range(1, len(t)):
            if measured:
                lp.set_dt(t[k] - t[k - 1])
            out.append(lp.update(math.sin(a * t[k])))
        error = np.abs(np.array(out) - exact).max()
        if measured:
            assert error < 2e-3
        else:
            assert error > 5e-3  # the test can fail: the fixed step is measurably wrong


def test_speed_observer_prediction_integrates_a_constant_acceleration_over_the_true_time():
    """Open loop (no update), constant a_model = 2 m/s^2: V(t) = V0 + a t exactly, whatever the steps."""
    observer = VehicleSpeedObserver(bandwidth=5.0, dt=DT)
    observer.initialise(10.0)
    t = _times(201)
    for k in range(1, len(t)):
        observer.set_dt(t[k] - t[k - 1])
        observer.predict(2.0)
    assert observer.speed == pytest.approx(10.0 + 2.0 * t[-1], rel=1e-12)
    # the gain is placed for the step's own dt: a double pole at exp(-omega_v dt)
    k1, k2 = observer.gains
    p = math.exp(-5.0 * JITTER[(len(t) - 2) % 2])
    assert (k1, k2) == pytest.approx((1 - p * p, -((1 - p) ** 2) / JITTER[(len(t) - 2) % 2]), rel=1e-12)


def test_body_slip_observer_under_jittered_steps_matches_the_uniform_one():
    """Noise-free bicycle data sampled 4/6 ms apart: the first-order hold over each step's width keeps the
    body-slip error below 0.1 % of its RMS (as at a uniform 5 ms, test_lateral.py); ignoring the jitter is
    several times worse."""
    run = simulate(front=16000.0, rear=24000.0, speed=15.0, steering=slalom(0.02),
                   yaw_moment=lambda t: 80.0 * math.sin(2 * math.pi * 0.3 * t), duration=6.0, dt=0.001)
    indices = np.round(_times(1200) * 1000).astype(int)
    samples = [run[i] for i in indices if i < len(run)]
    beta = np.array([s.beta for s in samples])
    errors = {}
    for measured in (True, False):
        obs = BodySlipObserver(mass=M, yaw_inertia=IZ, lf=LF, lr=LR, pole_slip=-5.0, pole_yaw_rate=-50.0, dt=DT)
        est = []
        for previous, s in itertools.pairwise([None, *samples]):
            if measured and previous is not None:
                obs.set_dt(s.t - previous.t)
            obs.set_model(front=16000.0, rear=24000.0, speed=15.0)
            obs.predict(steering_angle=s.steering, yaw_moment=s.yaw_moment)
            est.append(obs.update(yaw_rate=s.yaw_rate, lateral_acceleration=s.ay)[0])
        errors[measured] = np.sqrt(np.mean((np.array(est) - beta) ** 2)) / np.sqrt(np.mean(beta**2))
    assert errors[True] < 1e-3
    assert errors[False] > 3 * errors[True]


def _inputs(k: int):
    """A deterministic, varied input sequence for the whole cores (a launch with a slalom)."""
    t = 0.005 * k
    speed = 5.0 + 2.0 * t
    steer = 0.03 * math.sin(2 * math.pi * 0.5 * t)
    gamma = speed * steer / 1.53
    omega = speed / 0.26
    feedback = MotorFeedback(current_left=80.0 + 10 * math.sin(t), current_right=80.0 - 10 * math.sin(t),
                             speed_left=omega * 4.0 * 1.01, speed_right=omega * 4.0 * 1.012)
    wheels = WheelSpeeds(omega, omega * 1.001, omega * 1.01, omega * 1.012)
    imu = ImuReading(yaw_rate=gamma, ax=2.0, ay=speed * gamma)
    driver = DriverInput(steering_angle=steer, throttle=0.5, voltage_demand=100.0)
    return feedback, wheels, imu, driver


@pytest.mark.parametrize("dt", [0.004, 0.006])
def test_torque_observer_set_dt_equals_a_core_built_for_that_step(torque_params, dt):
    """set_dt reaches every part that integrates in time: a 5 ms core switched to dt steps exactly as a core
    built at dt."""
    built, switched = TorqueObserver(torque_params, dt=dt), TorqueObserver(torque_params, dt=DT)
    switched.set_dt(dt)
    for k in range(400):
        feedback, wheels, imu, driver = _inputs(k)
        assert switched.step(feedback, wheels, imu, driver) == built.step(feedback, wheels, imu, driver)


@pytest.mark.parametrize("dt", [0.004, 0.006])
def test_lateral_estimator_set_dt_equals_a_core_built_for_that_step(lateral_params, dt):
    """As above for the lateral estimator, but for the waits counted in steps (the gate's settling, the offsets'
    dwell: kept at the configured period's counts, LateralEstimator.set_dt), copied from the 5 ms core."""
    built, switched = LateralEstimator(lateral_params, dt=dt), LateralEstimator(lateral_params, dt=DT)
    built.gate.settle_steps = switched.gate.settle_steps
    built.offsets._dwell_steps = switched.offsets._dwell_steps
    switched.set_dt(dt)
    assert switched.dt == dt
    for k in range(600):
        feedback, wheels, imu, driver = _inputs(k)
        assert switched.step(imu, driver, wheels, feedback) == built.step(imu, driver, wheels, feedback), k


def test_set_dt_to_the_configured_step_changes_nothing(torque_params, lateral_params):
    """Lockstep never calls set_dt, and a call with the configured step is a no-op (bit-identical steps)."""
    plain, same = LateralEstimator(lateral_params, dt=DT), LateralEstimator(lateral_params, dt=DT)
    for k in range(200):
        feedback, wheels, imu, driver = _inputs(k)
        same.set_dt(DT)
        assert same.step(imu, driver, wheels, feedback) == plain.step(imu, driver, wheels, feedback)
    with pytest.raises(ValueError, match="dt"):
        TorqueObserver(torque_params).set_dt(math.nan)

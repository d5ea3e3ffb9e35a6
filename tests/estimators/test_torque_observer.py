"""Reaction-torque disturbance observer (eqs 5-15) and the traction estimate (eqs 16-20)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from estimator_longitudinal_model import Car, simulate
from scipy import signal

from edtsc_common.config import Entry
from edtsc_common.errors import ParameterError
from edtsc_common.signals import DriverInput, ImuReading, MotorFeedback, TractionEstimate, WheelSpeeds
from edtsc_estimators.params import TorqueObserverParams
from edtsc_estimators.torque_observer import DisturbanceObserver, TorqueObserver

DT = 0.005
J, KT, KF, FC, BAND, WC = 0.026975, 0.5, 0.01, 0.15, 2.0, 100.0


def make_dob() -> DisturbanceObserver:
    return DisturbanceObserver(inertia=J, torque_constant=KT, viscous_friction=KF, coulomb_friction=FC,
                               coulomb_speed_band=BAND, cutoff=WC, dt=DT)


def test_steady_state_reaction_torque_is_hand_computed():
    """I = 100 A, omega_m = 300 rad/s, constant: T_R = K_t I - K_f omega - F_c tanh(omega/eps)
    = 50 - 3 - 0.15 tanh(150) = 46.85 N m (eq. 15 at zero acceleration); T_D = T_R + F_c (eq. 14)."""
    dob = make_dob()
    for _ in range(50):
        torque = dob.update(100.0, 300.0)
    assert torque == pytest.approx(46.85, abs=1e-9)
    assert dob.disturbance_torque == pytest.approx(47.0, abs=1e-9)
    assert dob.static_torque(100.0, 300.0) == pytest.approx(46.85, abs=1e-12)
    # and backwards: friction opposes the motion, so it adds to the motor's braking torque
    assert dob.static_torque(-100.0, -300.0) == pytest.approx(-46.85, abs=1e-12)


def test_coulomb_sign_follows_the_speed_smoothly():
    dob = make_dob()
    assert dob.coulomb_torque(400.0) == pytest.approx(FC, rel=1e-12)
    assert dob.coulomb_torque(-400.0) == pytest.approx(-FC, rel=1e-12)
    assert dob.coulomb_torque(0.0) == 0.0
    assert dob.coulomb_torque(BAND) == pytest.approx(FC * math.tanh(1.0), rel=1e-12)


def test_load_step_estimate_follows_the_continuous_q_filter():
    """A load-torque step of 10 N m at t = 0 on a motor at constant current: the exact shaft speed (eq. 1
    solved analytically) fed to the observer gives T_R^ = Q(s) T_R, compared with scipy.signal.step of
    Q(s) = omega_c/(s + omega_c). The speed has a slope discontinuity at the step, which Tustin renders with a
    second-order error, bounded by (omega_c T)^2 / 8 = 3 % of the step; after 5/omega_c it is below 0.1 %."""
    current, w0, step = 60.0, 300.0, 10.0
    before = KT * current - KF * w0 - FC * math.tanh(w0 / BAND)  # load that holds w0 constant
    dob = make_dob()
    for _ in range(20):
        assert dob.update(current, w0) == pytest.approx(before, abs=1e-9)
    t = np.arange(100) * DT
    speed = w0 - (step / KF) * (1.0 - np.exp(-KF * t / J))  # J dw/dt = -step e^{-K_f t / J}
    estimate = np.array([dob.update(current, float(w)) for w in speed]) - before
    _, q_step = signal.step(([WC], [1.0, WC]), T=t)
    error = np.abs(estimate - step * q_step)
    assert error.max() <= (WC * DT) ** 2 / 8.0 * step
    assert error[t >= 5.0 / WC].max() <= 1e-3 * step


def test_constant_acceleration_is_exact_after_the_transient():
    """Tustin follows a ramp with exactly the continuous lag 1/omega_c, so -J s Q omega cancels and at constant
    domega/dt the estimate is the continuous Q[T_R] of eq. 11's T_R = K_t I - K_f omega - F_c - J domega/dt:
    T_R itself ramps (through K_f omega) and Q lags it by 1/omega_c, i.e. T_R + K_f domega/dt / omega_c."""
    dob = make_dob()
    accel, current = 150.0, 80.0
    for k in range(400):
        w = 100.0 + accel * k * DT
        torque = dob.update(current, w)
    reaction = KT * current - KF * w - FC * math.tanh(w / BAND) - J * accel
    assert torque == pytest.approx(reaction + KF * accel / WC, abs=1e-9)


STRAIGHT = DriverInput(steering_angle=0.0, throttle=1.0, voltage_demand=0.0)


def _readings(sample, *, front_scale: float = 1.0):
    wf = sample.front_wheel
    return (
        MotorFeedback(sample.current, sample.current, sample.motor_speed, sample.motor_speed),
        WheelSpeeds(wf * front_scale, wf, sample.motor_speed * 0.25, sample.motor_speed * 0.25),
        ImuReading(0.0, sample.acceleration, 0.0),
        STRAIGHT,
    )


HOLD = (KF * 5.0 / (0.25 * 0.23) + FC) / KT  # [A] the current that holds the rotor at 5 m/s (no wheel torque)


def _launch(t: float) -> float:
    """[A] rolling at 5 m/s, a 0.5 s ramp to 150 A more, hold, a 0.1 s ramp down to 40 A more (no steps: the
    motor's 11 ms L/R smooths a real current anyway)."""
    if t < 2.5:
        return HOLD + min(150.0, 300.0 * t)
    return HOLD + 150.0 - min(110.0, 1100.0 * (t - 2.5))


@pytest.fixture(scope="module")
def straight_run():
    return simulate(Car(), _launch, v0=5.0, duration=4.0)


def test_traction_estimate_matches_an_independent_straight_line_model(torque_params, straight_run):
    """Noise-free measurements of the longitudinal model above, nominal values equal to the model's.

    Reaction torque: the Q-filtered true T_R (scipy.signal.lsim of Q(s)), to 1 % of its peak (Tustin and the
    sampling of the current). Speed: the fusion follows the front wheels, which themselves slip by
    -(f_r Fz + J_w a / r) / C_kappa while the car accelerates (up to 8 cm/s here); the estimator models that
    slip (front_axle.py) with the model's own nominal values, so a tenth of it is left (what remains: a_x is
    the body's, not each wheel's, and the slip stiffness is read at the model's static load). The slip ratio
    (eq. 19) is then within 1e-3 of the model's from 5 m/s up.
    """
    observer = TorqueObserver(torque_params, dt=DT)
    estimates = [observer.step(*_readings(s)) for s in straight_run]
    true_torque = np.array([s.reaction_torque for s in straight_run])
    t = np.array([s.t for s in straight_run])
    _, q_torque, _ = signal.lsim(([WC], [1.0, WC]), true_torque, t, X0=[true_torque[0] / WC * WC])
    est_torque = np.array([e.reaction_torque_left for e in estimates])
    assert np.abs(est_torque - q_torque).max() < 0.01 * np.abs(true_torque).max()
    assert all(e.reaction_torque_right == e.reaction_torque_left for e in estimates)
    force = np.array([e.drive_force_left for e in estimates])
    assert np.allclose(force, est_torque / (0.25 * 0.23), rtol=1e-12)
    speed_error = np.array([e.vehicle_speed - s.speed for e, s in zip(estimates, straight_run, strict=True)])
    slip_error = np.array([e.slip_ratio_left - s.slip for e, s in zip(estimates, straight_run, strict=True)])
    front_wheel_error = max(abs(s.front_wheel * 0.23 - s.speed) for s in straight_run)
    assert front_wheel_error < 0.1  # the model's front tyres slip a little, not a lot
    assert np.abs(speed_error).max() < 0.1 * front_wheel_error
    assert np.abs(slip_error).max() < 1e-3
    assert max(s.slip for s in straight_run) > 0.02  # the launch does make slip to estimate


def test_eq16_alone_tracks_the_speed_while_the_front_wheels_are_gated_off(torque_params, straight_run):
    """One front wheel reads 20 % low (not rolling free): the fusion gates off and the speed is eq. 16 alone,
    integrated from the reaction torque. The model is exact here; what remains is the trapezoidal integration of
    5 ms samples, below 1 cm/s over the 19 m/s gained in 4 s."""
    observer = TorqueObserver(torque_params, dt=DT)
    errors = []
    for s in straight_run:
        e = observer.step(*_readings(s, front_scale=0.8))
        if s.t > 0.0:
            assert not observer.front_wheels_reliable
        errors.append(e.vehicle_speed - s.speed)
    assert abs(errors[0]) > 0.4  # the first step starts from the (wrong) front-wheel mean...
    observer = TorqueObserver(torque_params, dt=DT)
    observer.step(*_readings(straight_run[0]))  # ...so start from a good reading, then lose the fronts
    drift = [observer.step(*_readings(s, front_scale=0.8)).vehicle_speed - s.speed for s in straight_run[1:]]
    assert np.abs(drift).max() < 0.01


def test_fusion_absorbs_a_mass_mismatch_that_eq16_alone_does_not(torque_params, straight_run):
    """With the nominal mass 10 % high, eq. 16 alone under-predicts the launch (over 1 m/s after 4 s); the
    front-wheel fusion with its bias state keeps the error to a tenth of that (RMS)."""
    heavy = dataclasses.replace(torque_params, vehicle_mass=1.1 * torque_params.vehicle_mass)
    fused = TorqueObserver(heavy, dt=DT)
    alone = TorqueObserver(heavy, dt=DT)
    fused_error, alone_error = [], []
    for k, s in enumerate(straight_run):
        fused_error.append(fused.step(*_readings(s)).vehicle_speed - s.speed)
        alone_error.append(alone.step(*_readings(s, front_scale=1.0 if k == 0 else 0.8)).vehicle_speed - s.speed)
    alone_rms = float(np.sqrt(np.mean(np.square(alone_error))))
    assert np.abs(alone_error).max() > 1.0
    assert float(np.sqrt(np.mean(np.square(fused_error)))) < 0.1 * alone_rms


FREE_ROLLING_SLIP = -0.015 / 19.9758  # [-] -f_r / (B_x C_x) of a front tyre on a straight (config/tyre.yaml)


def test_rear_wheel_ground_speeds_include_the_yaw_rate(torque_params):
    """Turning left at gamma = 0.5 rad/s, V = 10 m/s without tyre slip angles, both rear wheels rolling at
    10 m/s: the inner (left) wheel's ground speed is V - gamma t/2 = 9.7 m/s, so it slips by +0.03, the outer by
    -0.0291 (eq. 19). The front wheels are steered to the kinematic angle tan(delta) = L gamma / V, along the
    axle's velocity, so they roll at sqrt(V^2 + (L gamma)^2) (times 1 + their free-rolling slip, which at a zero
    slip angle is the straight-running -f_r / (B_x C_x))."""
    observer = TorqueObserver(torque_params, dt=DT)
    gamma, v = 0.5, 10.0
    wm = v / (0.25 * 0.23)
    lateral = 1.53 * gamma
    front = math.sqrt(v * v + lateral * lateral) * (1.0 + FREE_ROLLING_SLIP) / 0.23
    steer = DriverInput(math.atan(lateral / v), 0.0, 0.0)
    torque = KF * wm + FC  # zero reaction torque
    for _ in range(5):
        e = observer.step(MotorFeedback(torque / KT, torque / KT, wm, wm),
                          WheelSpeeds(front - 0.6 * gamma / 0.23, front + 0.6 * gamma / 0.23, 0.0, 0.0),
                          ImuReading(gamma, 0.0, 0.0), steer)
    assert observer.front_wheels_reliable
    assert e.vehicle_speed == pytest.approx(v, abs=0.01)  # 5 steps of eq. 16 without the driving resistance
    assert e.slip_ratio_left == pytest.approx((v - (v - 0.3)) / v, abs=1e-3)
    assert e.slip_ratio_right == pytest.approx((v - (v + 0.3)) / (v + 0.3), abs=1e-3)


def test_encoder_dead_band_bounds_the_speed_without_pulling_it_to_zero(torque_params):
    """Creeping at 0.2 m/s the front encoders read 0; the speed estimate is not dragged to 0 by those readings,
    and a model drift above the 0.3 m/s dead band is pulled back to it."""
    observer = TorqueObserver(torque_params, dt=DT)
    v = 0.2
    wm = v / (0.25 * 0.23)
    hold = (KF * wm + FC * math.tanh(wm / BAND) + 0.015 * 260.0 * 9.80665 * math.tanh(v / 0.23) * 0.0575 / 2) / KT
    observer.step(MotorFeedback(hold, hold, wm, wm), WheelSpeeds(v / 0.23, v / 0.23, 0.0, 0.0), ImuReading(0, 0, 0),
                  STRAIGHT)
    for _ in range(200):
        e = observer.step(MotorFeedback(hold, hold, wm, wm), WheelSpeeds(0.0, 0.0, 0.0, 0.0), ImuReading(0, 0, 0),
                          STRAIGHT)
    assert e.vehicle_speed == pytest.approx(v, abs=0.02)
    for _ in range(1000):  # 5 A more than holding: the model drifts up (0.33 m/s^2), the readings say < 0.3 m/s
        e = observer.step(MotorFeedback(hold + 5, hold + 5, wm, wm), WheelSpeeds(0, 0, 0, 0), ImuReading(0, 0, 0),
                          STRAIGHT)
    assert e.vehicle_speed <= torque_params.front_wheel_dead_band + 0.02


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, None])
@pytest.mark.parametrize("field", ["feedback", "wheels", "imu", "driver"])
def test_non_finite_or_missing_input_holds_the_last_estimate(torque_params, straight_run, bad, field):
    observer = TorqueObserver(torque_params, dt=DT)
    reference = TorqueObserver(torque_params, dt=DT)
    for s in straight_run[:50]:
        good = observer.step(*_readings(s))
        reference.step(*_readings(s))
    feedback, wheels, imu, driver = _readings(straight_run[50])
    if field == "feedback":
        feedback = dataclasses.replace(feedback, current_left=bad)
    elif field == "wheels":
        wheels = dataclasses.replace(wheels, front_right=bad)
    elif field == "imu":
        imu = dataclasses.replace(imu, yaw_rate=bad)
    else:
        driver = dataclasses.replace(driver, steering_angle=bad)
    held = observer.step(feedback, wheels, imu, driver)
    assert not held.valid
    assert dataclasses.replace(held, valid=True) == good
    # the bad step left no trace: the estimates continue as if it had not happened
    for s in straight_run[51:80]:
        assert observer.step(*_readings(s)) == reference.step(*_readings(s))


def test_bad_input_on_the_first_step_gives_a_finite_invalid_estimate(torque_params):
    e = TorqueObserver(torque_params).step(MotorFeedback(math.nan, 0, 0, 0), WheelSpeeds(0, 0, 0, 0), None, None)
    assert not e.valid
    assert all(math.isfinite(getattr(e, f.name)) for f in dataclasses.fields(TractionEstimate) if f.name != "valid")


def test_reset_gives_the_outputs_of_a_fresh_observer(torque_params, straight_run):
    used = TorqueObserver(torque_params, dt=DT)
    for s in straight_run[:300]:
        used.step(*_readings(s, front_scale=0.9))
    used.reset()
    fresh = TorqueObserver(torque_params, dt=DT)
    for s in straight_run[:100]:
        assert used.step(*_readings(s)) == fresh.step(*_readings(s))


def test_same_inputs_give_bit_identical_outputs(torque_params, straight_run):
    a, b = TorqueObserver(torque_params, dt=DT), TorqueObserver(torque_params, dt=DT)
    for s in straight_run[:200]:
        assert a.step(*_readings(s)) == b.step(*_readings(s))


def test_bad_parameter_is_a_one_line_error_naming_the_key(estimator_entries):
    entries = dict(estimator_entries)
    entries["torque_observer.q_filter_cutoff"] = Entry(-1.0, "rad/s", "test")
    with pytest.raises(ParameterError, match=r"^torque_observer\.q_filter_cutoff: must be > 0"):
        TorqueObserverParams.from_values(entries, prefix="torque_observer")
    entries = dict(estimator_entries)
    entries["torque_observer.wheel_radius"] = Entry(0.23, "mm", "test")
    with pytest.raises(ParameterError, match=r"^torque_observer\.wheel_radius: unit 'mm'"):
        TorqueObserverParams.from_values(entries, prefix="torque_observer")


def test_every_config_leaf_has_the_code_unit(estimator_entries):
    """from_values with Entry objects checks each unit; every key of the file is read by one of the groups."""
    from edtsc_estimators.params import LateralEstimatorParams

    keys = set(TorqueObserverParams.keys(prefix="torque_observer")) | set(
        LateralEstimatorParams.keys(prefix="lateral_estimator"))
    assert keys == set(estimator_entries)
    for entry in estimator_entries.values():
        assert entry.source.strip()

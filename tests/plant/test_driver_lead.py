"""The driver's adaptive curvature feed-forward lead (driver_lead.py) against theory.

Synthetic cars written here: a pure delay and a first-order lag from the steering to the path curvature, whose
lags are known in closed form; then the driver itself on the linear bicycle of test_driver.py, to check the
option's wiring (fixed = today's driver, the clip, re-timing only where the feed-forward does not move).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import pytest
from test_driver import DT, Bicycle, make_driver

from edtsc_common.config import load_config
from edtsc_common.errors import ParameterError
from edtsc_plant.driver import DriverParams
from edtsc_plant.driver_lead import LeadAdaptationParams, LeadEstimator
from edtsc_plant.paths import ReferencePath

SPEED = 15.0  # [m/s]
BASE = LeadAdaptationParams(initial_lead=0.15, min_lag=-0.1, max_lag=0.3, memory=2.0, offset=0.0, driver_lag=0.1,
                            lead_min=0.02, lead_max=0.3, min_excitation=0.01, min_correlation=0.5,
                            time_constant=0.2, min_speed=4.0)


def steering(t: float) -> float:
    """[rad] a lane-change-like excitation: 0.5 and 0.8 Hz, incommensurate, so the correlation has one peak."""
    return 0.04 * math.sin(2 * math.pi * 0.5 * t) + 0.02 * math.sin(2 * math.pi * 0.8 * t + 1.0)


def run_delay_car(params: LeadAdaptationParams, delay: float, seconds: float = 12.0) -> LeadEstimator:
    """Path curvature = the steering's curvature delay [s] later (a whole number of steps), beta = 0; in steady
    state at the start (a past of constant steering)."""
    est = LeadEstimator(params, DT)
    shift = round(delay / DT)
    history = [steering(0.0)] * (shift + 1)
    for k in range(round(seconds / DT)):
        delta = steering(k * DT)
        history.append(delta)
        kappa = history[-1 - shift] / 1.53  # any gain: the lag does not depend on it
        est.update(delta, SPEED * kappa, SPEED, 0.0)
    return est


@pytest.mark.parametrize("delay", [0.0, 0.035, 0.08, 0.2])
def test_on_a_pure_delay_the_lag_and_the_lead_converge_to_the_delay(delay):
    est = run_delay_car(BASE, delay)
    # theory: the rates' cross-correlation of y(t) = u(t - D) peaks at D exactly; tolerance 1 ms (the parabola
    # through the 5 ms samples of a smooth peak)
    assert est.lag == pytest.approx(delay, abs=1e-3)
    assert est.lead == pytest.approx(BASE.driver_lag + delay + BASE.offset, abs=1e-3)


def test_a_fixed_offset_is_added_to_the_lead():
    est = run_delay_car(dataclasses.replace(BASE, offset=-0.03), 0.05)
    assert est.lead == pytest.approx(0.1 + 0.05 - 0.03, abs=1e-3)


def test_on_a_first_order_lag_the_lag_is_the_phase_delay_of_the_excitation():
    tau_c, f = 0.06, 0.5  # [s], [Hz]
    w = 2 * math.pi * f
    est = LeadEstimator(BASE, DT)
    a = math.exp(-DT / tau_c)
    kappa = 0.0
    for k in range(round(16.0 / DT)):
        delta = 0.05 * math.sin(w * k * DT)
        est.update(delta, SPEED * kappa, SPEED, 0.0)
        kappa = a * kappa + (1.0 - a) * delta  # exact step response of 1 / (tau_c s + 1), input held
    # theory: a sine through 1 / (tau_c s + 1) is delayed by atan(w tau_c) / w (59.3 ms here), plus the half step
    # that the zero-order hold adds (the response of step k is first seen at step k + 1); tolerance 1.5 ms
    expected = math.atan(w * tau_c) / w + 0.5 * DT
    assert est.lag == pytest.approx(expected, abs=1.5e-3)


def test_body_slip_rate_counts_as_path_curvature():
    # the CG's path curvature is (gamma + d beta/dt) / v: a car whose course turns by its body slip alone (yaw rate
    # zero) still shows the delay
    est = LeadEstimator(BASE, DT)
    shift = round(0.06 / DT)
    history = [steering(0.0)] * (shift + 1)
    beta = 0.0
    for k in range(round(12.0 / DT)):
        delta = steering(k * DT)
        history.append(delta)
        beta += DT * SPEED * history[-1 - shift] / 1.53  # d beta/dt = v kappa
        est.update(delta, 0.0, SPEED * math.cos(beta), SPEED * math.sin(beta))
    assert est.lag == pytest.approx(0.06, abs=1e-3)


def test_the_lead_stays_within_its_clip():
    late = run_delay_car(BASE, 0.25)  # tau_s + D = 0.35 s > T_max
    assert late.lag == pytest.approx(0.25, abs=1e-3)
    assert late.lead == pytest.approx(BASE.lead_max, abs=1e-9)
    early = run_delay_car(dataclasses.replace(BASE, offset=-0.3), 0.05)  # 0.1 + 0.05 - 0.3 < T_min
    assert early.lead == pytest.approx(BASE.lead_min, abs=1e-9)


def test_without_excitation_or_speed_the_lead_stays_where_it_started():
    straight = LeadEstimator(BASE, DT)
    for _ in range(2000):
        straight.update(0.01, SPEED * 0.01 / 1.53, SPEED, 0.0)  # steady cornering: no curvature change
    assert straight.lag is None and straight.lead == BASE.initial_lead
    slow = LeadEstimator(BASE, DT)
    for k in range(2000):
        slow.update(steering(k * DT), 0.0, 3.0, 0.0)  # below min_speed
    assert slow.lag is None and slow.lead == BASE.initial_lead


def test_no_retime_no_lead_change():
    est = LeadEstimator(BASE, DT)
    for k in range(round(12.0 / DT)):
        delta = steering(k * DT)
        est.update(delta, SPEED * delta / 1.53, SPEED, 0.0, retime=False)
    assert est.lag == pytest.approx(0.0, abs=1e-3)  # estimated ...
    assert est.lead == BASE.initial_lead  # ... but never applied


# --- the option in the driver --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def params() -> DriverParams:
    return DriverParams.from_values(load_config(), prefix="driver")


def slalom_path() -> ReferencePath:
    """Straight, then four S-bends (curvature +-0.04 1/m, 12 m clothoid ramps) with straights between."""
    s, k, pos = [0.0, 30.0], [0.0, 0.0], 30.0
    for _ in range(4):
        for value in (0.04, 0.04, -0.04, -0.04, 0.0, 0.0):
            pos += 12.0 if value != k[-1] else 6.0
            s.append(pos)
            k.append(value)
        pos += 30.0
        s.append(pos)
        k.append(0.0)
    return ReferencePath.from_curvature(s, k)


def drive(driver, speed: float, seconds: float) -> list[tuple[float, float, float, float]]:
    """(steering, lead, path distance, speed) per step on the bicycle."""
    car = Bicycle(speed)
    out = []
    for k in range(round(seconds / DT)):
        v = math.hypot(car.u, car.vy)  # the driver's speed
        cmd = driver.step(t=k * DT, x=car.x, y=car.y, yaw=car.yaw, vx=car.u, vy=car.vy, yaw_rate=car.r,
                          motor_speed_left=0.0, motor_speed_right=0.0)
        out.append((cmd.steering_angle, driver.feedforward_time, driver.progress, v))
        car.step(cmd.steering_angle, DT)
    return out


def test_fixed_is_todays_driver_and_a_pinned_adaptive_lead_steers_the_same(params):
    fixed = dataclasses.replace(params, feedforward_adaptation="fixed")
    base = drive(make_driver(fixed, slalom_path(), speed=SPEED), SPEED, 16.0)
    assert make_driver(fixed, slalom_path()).lead_estimator is None
    assert all(lead == params.feedforward_time for _, lead, _, _ in base)
    # adaptive with T_min = T_max = T_ff: the estimator runs, the lead cannot move, so every steering output is
    # the fixed driver's, bit for bit (the adaptation acts only through the lead)
    pinned = dataclasses.replace(params, feedforward_adaptation="adaptive", feedforward_time_min=0.15,
                                 feedforward_time_max=0.15, feedforward_time=0.15)
    fixed_015 = dataclasses.replace(fixed, feedforward_time=0.15)
    a = drive(make_driver(pinned, slalom_path(), speed=SPEED), SPEED, 16.0)
    b = drive(make_driver(fixed_015, slalom_path(), speed=SPEED), SPEED, 16.0)
    assert [x[0] for x in a] == [x[0] for x in b]


def test_the_adaptive_lead_moves_only_where_the_feedforward_does_not(params):
    adaptive = dataclasses.replace(params, feedforward_adaptation="adaptive")
    path = slalom_path()
    log = drive(make_driver(adaptive, path, speed=SPEED), SPEED, 40.0)
    moved = [(s, v) for (_, a, _, _), (_, b, s, v) in itertools.pairwise(log) if a != b]
    assert moved  # it did adapt
    for s, v in moved:  # the lead after step k was set at s_k: the path's curvature over s + v [T_min, T_max]
        window = [path.curvature(s + v * (params.feedforward_time_min + i * (params.feedforward_time_max
                                                                            - params.feedforward_time_min) / 8))
                  for i in range(9)]
        assert max(window) - min(window) <= params.feedforward_retime_curvature
    leads = [lead for _, lead, _, _ in log]
    assert params.feedforward_time_min <= min(leads) and max(leads) <= params.feedforward_time_max


def test_a_bad_clip_or_mode_is_a_one_line_error_naming_the_key(params):
    bad = dataclasses.replace(params, feedforward_adaptation="adaptive", feedforward_time_min=0.3,
                              feedforward_time_max=0.1)
    with pytest.raises(ParameterError, match=r"driver\.feedforward_time_max"):
        make_driver(bad, slalom_path())
    values = dict(load_config())
    values["driver.feedforward_adaptation"] = "sometimes"
    with pytest.raises(ParameterError, match=r"driver\.feedforward_adaptation"):
        DriverParams.from_values(values, prefix="driver")

"""Cornering-stiffness RLS (eqs 26-33) and the adaptive body-slip observer (eqs 34-41)."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from estimator_bicycle_model import IZ, LF, LR, M, simulate, slalom, with_noise
from scipy import integrate

from edtsc_common.config import Entry, load_config
from edtsc_common.errors import ParameterError
from edtsc_common.signals import DriverInput, ImuReading, LateralEstimate, MotorFeedback, MotorVoltage, WheelSpeeds
from edtsc_estimators.factory import make_lateral_estimator
from edtsc_estimators.lateral import (
    BodySlipObserver,
    CorneringStiffnessRLS,
    LateralEstimator,
    bicycle_matrices,
    observer_gain,
)
from edtsc_estimators.lateral.bicycle import foh_coefficients
from edtsc_estimators.params import LateralEstimatorParams
from edtsc_plant.params import load_plant_params
from edtsc_plant.simulator import PlantSimulator

DT = 0.005
WHEELBASE, TRACK, RADIUS = LF + LR, 1.2, 0.23


def matrices(cf, cr, v):
    return bicycle_matrices(front=cf, rear=cr, speed=v, mass=M, yaw_inertia=IZ, lf=LF, lr=LR)


# --- the model matrices --------------------------------------------------------------------------------------
def test_matrices_reproduce_eqs_21_to_23_written_independently():
    """A x + B u equals (dbeta/dt, dgamma/dt) from eqs 21-23 with per-tyre forces, and C x + D u equals
    (gamma, v (dbeta/dt + gamma)), for random states, inputs, stiffnesses and speeds (to 1e-12 relative)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        cf, cr = rng.uniform(2e3, 6e4, 2)
        v = rng.uniform(3.0, 60.0)
        beta, gamma, delta, nz = rng.normal(0, [0.05, 0.5, 0.05, 200.0])
        yf = cf * (delta - beta - LF * gamma / v)
        yr = cr * (LR * gamma / v - beta)
        beta_dot = 2.0 * (yf + yr) / (M * v) - gamma  # eq. 21
        gamma_dot = (nz - (-2.0 * LF * yf + 2.0 * LR * yr)) / IZ  # eqs 22-23: N_t = -2 l_f Y_f + 2 l_r Y_r
        a, b, c, d = (np.array(m) for m in matrices(cf, cr, v))
        x, u = np.array([beta, gamma]), np.array([delta, nz])
        assert np.allclose(a @ x + b @ u, [beta_dot, gamma_dot], rtol=1e-12, atol=1e-12)
        assert np.allclose(c @ x + d @ u, [gamma, v * (beta_dot + gamma)], rtol=1e-12, atol=1e-12)


def test_matrices_hand_computed_case():
    """M = 1000 kg, I = 1000 kg m^2, l_f = l_r = 1 m, C_f = C_r = 10 kN/rad, v = 10 m/s:
    a11 = -2 (2e4)/(1e4) = -4, a12 = -1, a21 = 0, a22 = -2 (2e4)/(1e4) = -4, b11 = 2, b21 = 20, b22 = 1e-3."""
    a, b, c, d = bicycle_matrices(front=1e4, rear=1e4, speed=10.0, mass=1000.0, yaw_inertia=1000.0, lf=1.0, lr=1.0)
    assert a == ((-4.0, -1.0), (0.0, -4.0))
    assert b == ((2.0, 0.0), (20.0, 0.001))
    assert c == ((0.0, 1.0), (-40.0, 0.0))
    assert d == ((0.0, 0.0), (20.0, 0.0))


def test_printed_eq41_gain_does_not_stabilise_the_observer():
    """Paper erratum: with the printed K(theta) of eq. 41 (C_f 10 kN/rad, C_r 12 kN/rad, v 10 m/s, poles -20 and
    -40 1/s), A - K C has an eigenvalue in the right half plane, so the printed gain cannot be used."""
    cf, cr, v, l1, l2 = 1e4, 1.2e4, 10.0, -20.0, -40.0
    a, _, c, _ = (np.array(m) for m in matrices(cf, cr, v))
    k = np.array([
        [l1 * l2 * (LF * cf - LR * cr) * IZ / (2 * cf * cr * WHEELBASE**2) - 1.0, 1.0 / v],
        [-(l1 + l2), M * (LF**2 * cf + LR**2 * cr) / (IZ * (LF * cf + LR * cr))],
    ])
    assert np.linalg.eigvals(a - k @ c).real.max() > 0.0


def test_observer_gain_places_the_poles_for_every_stiffness_pair_and_speed(lateral_params):
    """Over the whole projection range of the stiffnesses (a 9 x 9 grid) and 3..80 m/s, the eigenvalues of
    A - K C are exactly (lambda_1, lambda_2) (to 1e-9 relative): real, negative, speed-independent."""
    p = lateral_params
    poles = sorted([p.observer_pole_slip, p.observer_pole_yaw_rate])
    for cf, cr, v in itertools.product(np.linspace(p.stiffness_min, p.stiffness_max, 9),
                                       np.linspace(p.stiffness_min, p.stiffness_max, 9),
                                       (p.min_speed, 5.0, 10.0, 20.0, 40.0, 80.0)):
        a, _, c, _ = matrices(cf, cr, v)
        k = observer_gain(a=a, speed=v, pole_slip=p.observer_pole_slip, pole_yaw_rate=p.observer_pole_yaw_rate)
        closed = np.array(a) - np.array(k) @ np.array(c)
        eig = np.linalg.eigvals(closed)
        assert np.all(eig.real < 0.0)
        assert np.allclose(np.sort(eig.real), poles, rtol=1e-9)
        assert np.allclose(eig.imag, 0.0, atol=1e-9 * abs(poles[0]))


def test_first_order_hold_coefficients_integrate_a_linear_forcing_exactly():
    """x' = lambda x + w(t), w linear from w0 to w1 over one step: (phi, g1, g2) against scipy.integrate.quad."""
    for pole in (-5.0, -50.0, -300.0):
        phi, g1, g2 = foh_coefficients(pole, DT)
        x0, w0, w1 = 0.3, -2.0, 5.0
        def integrand(s, pole=pole, w0=w0, w1=w1):
            return math.exp(pole * (DT - s)) * (w0 + (w1 - w0) * s / DT)

        forced, _ = integrate.quad(integrand, 0.0, DT, epsabs=1e-15, epsrel=1e-13)
        assert phi * x0 + g1 * w0 + g2 * w1 == pytest.approx(math.exp(pole * DT) * x0 + forced, rel=1e-11)


# --- the observer --------------------------------------------------------------------------------------------
def _observe(samples, *, cf, cr, v, pole_slip=-5.0, pole_yaw=-50.0):
    obs = BodySlipObserver(mass=M, yaw_inertia=IZ, lf=LF, lr=LR, pole_slip=pole_slip, pole_yaw_rate=pole_yaw, dt=DT)
    out = []
    for s in samples:
        obs.set_model(front=cf, rear=cr, speed=v)
        obs.predict(steering_angle=s.steering, yaw_moment=s.yaw_moment)
        out.append(obs.update(yaw_rate=s.yaw_rate, lateral_acceleration=s.ay))
    return obs, np.array(out)


def test_observer_with_true_stiffnesses_tracks_the_body_slip():
    """Noise-free bicycle data with torque-vectoring yaw moment: the first-order-hold integration of eq. 34 is
    second order in dt, so the body slip error stays below 0.1 % of its RMS."""
    run = simulate(front=16000.0, rear=24000.0, speed=15.0, steering=slalom(0.02),
                   yaw_moment=lambda t: 80.0 * math.sin(2 * math.pi * 0.3 * t), duration=6.0)
    _, est = _observe(run, cf=16000.0, cr=24000.0, v=15.0)
    beta = np.array([s.beta for s in run])
    gamma = np.array([s.yaw_rate for s in run])
    assert np.sqrt(np.mean((est[:, 0] - beta) ** 2)) < 1e-3 * np.sqrt(np.mean(beta**2))
    assert np.sqrt(np.mean((est[:, 1] - gamma) ** 2)) < 1e-3 * np.sqrt(np.mean(gamma**2))


def test_observer_error_decays_at_the_assigned_pole():
    """Constant steering, started with a body-slip error of 0.05 rad: after 0.4 s it is 0.05 exp(-5 x 0.4),
    to 1 % (the yaw-rate error pole, -50 1/s, is decoupled by the gain)."""
    run = simulate(front=16000.0, rear=24000.0, speed=15.0, steering=lambda t: 0.02, duration=3.0)[-200:]
    obs, _ = _observe(run[:1], cf=16000.0, cr=24000.0, v=15.0)
    obs.slip += 0.05
    errors = []
    for s in run[1:81]:
        obs.set_model(front=16000.0, rear=24000.0, speed=15.0)
        obs.predict(steering_angle=s.steering, yaw_moment=0.0)
        errors.append(obs.update(yaw_rate=s.yaw_rate, lateral_acceleration=s.ay)[0] - s.beta)
    assert errors[-1] == pytest.approx(0.05 * math.exp(-5.0 * 80 * DT), rel=0.01)


@pytest.mark.parametrize("speed", [3.5, 10.0, 25.0])
def test_relaxed_observer_tracks_the_body_slip_of_tyres_with_relaxation(speed):
    """Noise-free bicycle data whose tyre forces lag their slip angles by sigma / v (sigma = 0.25 m, the plant's
    lateral relaxation length), slalom steering: the observer with the same lag in its body-slip row
    (set_model(relaxation=1 - exp(-dt v / sigma))) tracks beta to 1.5 % of its RMS; the paper's instantaneous-force
    observer, which reads the lagging a_y as a larger body slip, is at least 4x worse (measured 1.5-6.8 %
    against 0.3-1.0 %). 3.5 m/s: the lag pole v / sigma (14 1/s) is below the yaw-rate pole (-50 1/s), where a
    relaxed yaw-rate row would be unstable."""
    sigma = 0.25
    run = simulate(front=13000.0, rear=21000.0, speed=speed, steering=slalom(0.03 if speed < 20.0 else 0.01),
                   duration=8.0, relaxation_length=sigma)
    beta = np.array([s.beta for s in run])[200:]  # from 1 s on: the start-up transient left out
    errors = {}
    for gain in (1.0, 1.0 - math.exp(-DT * speed / sigma)):
        obs = BodySlipObserver(mass=M, yaw_inertia=IZ, lf=LF, lr=LR, pole_slip=-5.0, pole_yaw_rate=-50.0, dt=DT)
        est = []
        for s in run:
            obs.set_model(front=13000.0, rear=21000.0, speed=speed, relaxation=gain)
            obs.predict(steering_angle=s.steering, yaw_moment=s.yaw_moment)
            est.append(obs.update(yaw_rate=s.yaw_rate, lateral_acceleration=s.ay)[0])
        errors[gain] = np.sqrt(np.mean((np.array(est[200:]) - beta) ** 2)) / np.sqrt(np.mean(beta**2))
    paper, relaxed = errors.values()
    assert relaxed < 0.015
    assert relaxed < paper / 4.0


# --- the RLS core --------------------------------------------------------------------------------------------
def _rls(**kw):
    base = dict(initial_front=8000.0, initial_rear=36000.0, initial_variance=2.5e7, measurement_variance_front=900.0,
                measurement_variance_rear=900.0, forgetting_factor=0.995, variance_min=4e4, variance_max=1e8,
                stiffness_min=2000.0, stiffness_max=60000.0)
    base.update(kw)
    return CorneringStiffnessRLS(**base)


def _axle_data(samples, cf, cr, v, *, seed):
    """Axle forces (eq. 28's Y) with 30 N noise and the true-slip regressors of eq. 30 (xi = -2 alpha)."""
    rng = np.random.default_rng(seed)
    rows = []
    for s in samples:
        alpha_f = s.beta + LF * s.yaw_rate / v - s.steering
        alpha_r = s.beta - LR * s.yaw_rate / v
        c_f, c_r = (cf(s.t), cr(s.t)) if callable(cf) else (cf, cr)
        noise_f, noise_r = 30.0 * rng.standard_normal(2)
        rows.append((-2 * c_f * alpha_f + noise_f, -2 * c_r * alpha_r + noise_r, -2 * alpha_f, -2 * alpha_r))
    return rows


def test_rls_converges_to_known_stiffnesses_and_reconverges_after_a_step():
    """Bicycle-model data (true stiffnesses 16/24 kN/rad, a -40 % step at 6 s: a wet road), forces with 30 N
    noise. From 50 % off the estimates are within 4 % after 2 s (with 1 s of memory and 30 N noise the estimate
    noise is ~1 %, up to 3 % where the slalom's slip angles cross zero); 2 s after the step within 10 %, 4 s after
    it within 4 %."""
    def cf(t):
        return 16000.0 if t < 6.0 else 9600.0

    def cr(t):
        return 24000.0 if t < 6.0 else 14400.0

    run = simulate(front=cf, rear=cr, speed=20.0, steering=slalom(0.02), duration=10.0)
    rls = _rls()
    history = []
    for s, (yf, yr, xf, xr) in zip(run, _axle_data(run, cf, cr, 20.0, seed=2), strict=True):
        rls.predict()
        rls.update(force_front=yf, force_rear=yr, regressor_front=xf, regressor_rear=xr)
        history.append((s.t, rls.front / cf(s.t) - 1.0, rls.rear / cr(s.t) - 1.0))
    h = np.array(history)
    assert np.abs(h[(h[:, 0] >= 2.0) & (h[:, 0] < 6.0), 1:]).max() < 0.04
    assert np.abs(h[(h[:, 0] >= 8.0), 1:]).max() < 0.10
    assert np.abs(h[(h[:, 0] >= 10.0 - DT), 1:]).max() < 0.04


def test_scalar_recursions_equal_the_matrix_form_of_eqs_31_to_33():
    """With xi and R diagonal, eqs 31-33 in matrix form (numpy, with Gamma/rho forgetting) give the same theta
    and Gamma as the two scalar recursions, and Gamma stays diagonal."""
    rng = np.random.default_rng(11)
    rho, r = 0.99, np.diag([900.0, 1600.0])
    rls = _rls(forgetting_factor=rho, measurement_variance_front=900.0, measurement_variance_rear=1600.0,
               variance_min=1e-9, variance_max=1e12, stiffness_min=1e-9, stiffness_max=1e9)
    theta = np.array([8000.0, 36000.0])
    gamma = np.diag([2.5e7, 2.5e7])
    for _ in range(300):
        xi = np.diag(rng.uniform(-0.06, 0.06, 2))
        y = xi @ np.array([16000.0, 24000.0]) + rng.normal(0, 30, 2)
        gamma = gamma / rho
        k = gamma @ xi.T @ np.linalg.inv(r + xi @ gamma @ xi.T)  # eq. 32
        theta = theta + k @ (y - xi @ theta)  # eq. 31
        gamma = (np.eye(2) - k @ xi) @ gamma  # eq. 33
        rls.predict()
        rls.update(force_front=y[0], force_rear=y[1], regressor_front=xi[0, 0], regressor_rear=xi[1, 1])
        assert np.allclose([rls.front, rls.rear], theta, rtol=1e-9)
        assert np.allclose([rls.variance_front, rls.variance_rear], np.diag(gamma), rtol=1e-9)
        assert gamma[0, 1] == 0.0 and gamma[1, 0] == 0.0


def test_covariance_neither_blows_up_nor_freezes_and_theta_stays_in_bounds():
    rls = _rls(initial_variance=1e6)
    for _ in range(20000):  # forgetting without information: capped at variance_max, not beyond
        rls.predict()
        rls.update(force_front=0.0, force_rear=0.0, regressor_front=0.0, regressor_rear=0.0)
    assert rls.variance_front == 1e8 and rls.variance_rear == 1e8
    for _ in range(20000):  # strong, repeated information: floored at variance_min, the gain never vanishes
        rls.predict()
        rls.update(force_front=-0.2 * 16000, force_rear=-0.2 * 24000, regressor_front=-0.2, regressor_rear=-0.2)
    assert rls.variance_front == 4e4 and rls.variance_rear == 4e4
    assert rls.front == pytest.approx(16000.0, rel=1e-6) and rls.rear == pytest.approx(24000.0, rel=1e-6)
    rls.predict()
    rls.update(force_front=1e7, force_rear=-1e7, regressor_front=0.01, regressor_rear=0.01)  # a wild outlier
    assert rls.front == 60000.0 and rls.rear == 2000.0


def test_gated_off_axle_is_left_untouched():
    rls = _rls()
    before = (rls.front, rls.variance_front)
    rls.predict(front=False, rear=True)
    rls.update(force_front=5e3, force_rear=-800.0, regressor_front=0.1, regressor_rear=-0.04, front=False, rear=True)
    assert (rls.front, rls.variance_front) == before
    assert rls.rear != 36000.0


# --- the whole lateral estimator ----------------------------------------------------------------------------
def _readings(s, v, *, gyro_offset=0.0, ay_offset=0.0, current_diff=0.0):
    wf = math.hypot(v, WHEELBASE * s.yaw_rate) / RADIUS
    half = 0.5 * TRACK * s.yaw_rate / RADIUS
    return (ImuReading(s.yaw_rate + gyro_offset, 0.0, s.ay + ay_offset), DriverInput(s.steering, 0.0, 0.0),
            WheelSpeeds(wf - half, wf + half, v / RADIUS - half, v / RADIUS + half),
            MotorFeedback(-0.5 * current_diff, 0.5 * current_diff, 0.0, 0.0))


def _run(params, samples, v, **kw):
    est = LateralEstimator(params, dt=DT)
    return est, [est.step(*_readings(s, v, **kw)) for s in samples]


@pytest.fixture(scope="module")
def slalom_run():
    """20 m/s slalom within the linear tyre region (|a_y| up to 2.3 m/s^2), gyro 0.003 rad/s and a_y 0.05 m/s^2
    noise (the plant's sensor levels)."""
    clean = simulate(front=16000.0, rear=24000.0, speed=20.0, steering=slalom(0.015), duration=12.0)
    return with_noise(clean, seed=5, yaw_rate_std=0.003, ay_std=0.05)


def _synthetic_params(params, cf0, cr0):
    """The estimator's model set to the synthetic car's: no control-step delay between steering and car, no tyre
    relaxation, no downforce or load transfer (constant stiffnesses), and a linear tyre. The observer and eq. 30's
    regressor scale C by the nominal tyre's secant/linear ratio f(x) / (B C x) (lateral.py); the synthetic car's
    tyres are linear, so the nominal shape is made as nearly linear as its bounds allow: peak slip angles of
    0.49 rad (tan 0.535, B = 4.6 /rad), where 1 - ratio ~ (B x)^2 (E/3 + 1/3 + C^2/6) is 0.3 % at the slalom's
    largest rear slip angle, 0.015 rad (front 0.019 rad: 0.5 %), against 6.7 % with the car's nominal 0.11 rad rear
    peak (B = 22.1 /rad), which made the true stiffnesses no fixed point (the rear drifted beyond the 2 %)."""
    return dataclasses.replace(params, initial_stiffness_front=cf0, initial_stiffness_rear=cr0, steering_delay_steps=0,
                               relaxation_length=0.0, downforce_area=0.0, cg_height=0.0,
                               tyre_front_lateral_peak_slip_angle=0.49, tyre_rear_lateral_peak_slip_angle=0.49)


def _understeer(cf, cr):
    return LR / cf - LF / cr  # eq. 25 without its constant M / (2 L)


def test_true_stiffnesses_are_a_fixed_point(lateral_params, slalom_run):
    _, out = _run(_synthetic_params(lateral_params, 16000.0, 24000.0), slalom_run, 20.0)
    assert any(e.rls_updated for e in out)
    assert all(abs(e.cornering_stiffness_front / 16000.0 - 1.0) < 0.02 for e in out)
    assert all(abs(e.cornering_stiffness_rear / 24000.0 - 1.0) < 0.02 for e in out)
    beta = np.array([s.beta for s in slalom_run])
    error = np.array([e.body_slip_angle for e in out]) - beta
    assert np.sqrt(np.mean(error[200:] ** 2)) < 0.1 * np.sqrt(np.mean(beta**2))


@pytest.mark.parametrize("start", [(10000.0, 30000.0), (24000.0, 16000.0)])
def test_stiffnesses_converge_from_a_wrong_start(lateral_params, slalom_run, start):
    """From -37 %/+25 % (or +50 %/-33 %, an oversteering guess): the understeer gradient of eq. 25, the
    combination the lateral force balance fixes, is within 8 % after 4 s and 4 % on average (the regressor
    carries the gyro noise through beta^ and l gamma / v, which biases least squares low, errors in variables,
    about 3 % here); each stiffness is within 10 % after 12 s (the front/rear split is learnt from the
    yaw-acceleration transients only, hence slower)."""
    _, out = _run(_synthetic_params(lateral_params, *start), slalom_run, 20.0)
    true_k = _understeer(16000.0, 24000.0)
    k_error = np.array([_understeer(e.cornering_stiffness_front, e.cornering_stiffness_rear) / true_k - 1.0
                        for s, e in zip(slalom_run, out, strict=True) if s.t >= 4.0])
    assert np.abs(k_error).max() < 0.08
    assert np.abs(k_error).mean() < 0.04
    assert out[-1].cornering_stiffness_front == pytest.approx(16000.0, rel=0.10)
    assert out[-1].cornering_stiffness_rear == pytest.approx(24000.0, rel=0.10)


def test_observer_model_is_the_nominal_tyres_secant_stiffness_at_the_last_steps_slip(lateral_params, slalom_run):
    """Beyond the paper: the observer's model stiffnesses are C times the nominal tyre's secant/linear ratio
    f(x) / (B C x) at the previous step's slip angles (delta - beta^ - l_f gamma / v, l_r gamma / v - beta^; the
    rear wheels here roll free, kappa ~ 0), so a11 = -2 (C_f r_f + C_r r_r) / (M v) to 1e-9 at every step. With the
    car's nominal shape (rear peak 0.11 rad) the slalom's slip angles take up to 8 % off the linear stiffness."""
    params = dataclasses.replace(_synthetic_params(lateral_params, 16000.0, 24000.0),
                                 tyre_front_lateral_peak_slip_angle=lateral_params.tyre_front_lateral_peak_slip_angle,
                                 tyre_rear_lateral_peak_slip_angle=lateral_params.tyre_rear_lateral_peak_slip_angle)
    est = LateralEstimator(params, dt=DT)
    est.step(*_readings(slalom_run[0], 20.0))
    smallest = 1.0
    for last, s in itertools.pairwise(slalom_run):
        v = est.speed
        beta = est.observer.slip
        ratio_f = est.tyre_front.secant_ratio(last.steering - beta - LF * last.yaw_rate / v, 0.0)
        ratio_r = est.tyre_rear.secant_ratio(LR * last.yaw_rate / v - beta, 0.0)
        front, rear = est.rls.front, est.rls.rear  # the stiffnesses this step's observer runs on
        est.step(*_readings(s, 20.0))
        assert not est.friction_authority
        a11 = est.observer.matrices["A"][0][0]
        assert a11 == pytest.approx(-2.0 * (front * ratio_f + rear * ratio_r) / (M * v), rel=1e-9)
        smallest = min(smallest, ratio_f, ratio_r)
    assert 0.90 < smallest < 0.95  # measured 0.921


def test_friction_path_keeps_out_of_the_linear_region(lateral_params, slalom_run):
    """In the linear-tyre slalom (the synthetic car's stiffnesses are not the nominal tyre's B C mu Fz at any single
    mu) the friction EKF runs but never takes over: the RLS is in charge there."""
    est = LateralEstimator(_synthetic_params(lateral_params, 16000.0, 24000.0), dt=DT)
    authority = []
    for s in slalom_run:
        est.step(*_readings(s, 20.0))
        authority.append(est.friction_authority)
    assert est.friction.p_mm < lateral_params.friction_initial_variance  # it did update
    assert not any(authority)


def test_friction_path_hands_its_certainty_to_the_rls_with_the_stiffness():
    """When the friction path writes mu B C Fz_static / 2 into theta (mu_jump, open loop: steady cornering on the
    wet road at 80-100 % of the grip), it also writes the variances P_mu (B C Fz_static / 2)^2, bounded to
    [variance_min, variance_max]: the RLS resumes from the friction path's figure with its certainty (module
    docstring: without it, one marginal RLS sample on track moved C_r 13 % low)."""
    values = load_config(scenario="mu_jump", overrides={}).values_dict()
    plant = PlantSimulator(load_plant_params(values), seed=1)
    est = make_lateral_estimator(values)
    p = est.params
    gravity_load = p.vehicle_mass * p.gravity / est.wheelbase
    per_mu = (0.5 * est.tyre_front.cornering_coefficient * gravity_load * p.cg_to_rear_axle,
              0.5 * est.tyre_rear.cornering_coefficient * gravity_load * p.cg_to_front_axle)
    written = 0
    while not plant.finished:
        imu, wheels, feedback = plant.sensors()
        driver = plant.driver_input()
        before = (est.rls.front, est.rls.rear)
        out = est.step(imu, driver, wheels, feedback)
        if est.friction_authority and not out.rls_updated and (est.rls.front, est.rls.rear) != before:
            written += 1
            for variance, factor in ((est.rls.variance_front, per_mu[0]), (est.rls.variance_rear, per_mu[1])):
                expected = min(max(est.friction.p_mm * factor * factor, p.variance_min), p.variance_max)
                assert variance == pytest.approx(expected, rel=1e-12)
            assert est.rls.front == pytest.approx(est.friction.mu * per_mu[0], rel=1e-12)
        plant.step(MotorVoltage(driver.voltage_demand, driver.voltage_demand))
    assert written > 500  # measured 953 steps (4.8 s) of quasi-steady limit cornering


def test_no_update_on_a_straight(lateral_params):
    straight = with_noise(simulate(front=16000.0, rear=24000.0, speed=20.0, steering=lambda t: 0.0, duration=4.0),
                          seed=3, yaw_rate_std=0.003, ay_std=0.05)
    est, out = _run(lateral_params, straight, 20.0)
    assert not any(e.rls_updated for e in out)
    assert est.rls.front == lateral_params.initial_stiffness_front
    assert est.rls.variance_front == lateral_params.initial_variance
    # the output is the static-load estimate times the axle's load factor (downforce at 20 m/s)
    assert out[-1].cornering_stiffness_front == pytest.approx(
        lateral_params.initial_stiffness_front * est.load_factor_front, rel=1e-12)


def test_load_factors_follow_downforce_and_load_transfer(lateral_params):
    """At 27.78 m/s, 1/2 1.2 2.0 v^2 = 926 N of downforce, 45 % front: the front axle (static 260 g 0.70 / 1.53
    = 1166.6 N) gains 416.7 N, the rear (1383.1 N) 509.3 N; braking at 5 m/s^2 the tyres carry M a_x + F_drag =
    -1300 + 1/2 1.2 1.0 v^2 = -836.9 N, which moves h 836.9 / L = 164.1 N forward (after F(s) has settled; the drag
    acts at CG height and moves no load)."""
    est = LateralEstimator(lateral_params, dt=DT)
    g = lateral_params.gravity
    static_f, static_r = 260.0 * g * 0.70 / 1.53, 260.0 * g * 0.83 / 1.53
    for _ in range(200):
        front, rear = est.loads.update(27.78, -5.0)
    downforce = 0.5 * 1.2 * 2.0 * 27.78**2
    transfer = 0.30 * (260.0 * 5.0 - 0.5 * 1.2 * 1.0 * 27.78**2) / 1.53
    assert transfer == pytest.approx(164.1, abs=0.05)
    assert front == pytest.approx((static_f + 0.45 * downforce + transfer) / static_f, rel=1e-9)
    assert rear == pytest.approx((static_r + 0.55 * downforce - transfer) / static_r, rel=1e-9)


def test_low_speed_gives_the_kinematic_body_slip_and_no_update(lateral_params):
    est = LateralEstimator(lateral_params, dt=DT)
    delta = 0.3
    gamma = 1.0 * math.tan(delta) / WHEELBASE  # kinematic turn at 1 m/s
    for _ in range(100):
        e = est.step(ImuReading(gamma, 0.0, 1.0 * gamma), DriverInput(delta, 0.0, 0.0),
                     WheelSpeeds(4.4, 4.4, 4.35, 4.35), MotorFeedback(0.0, 0.0, 0.0, 0.0))
    assert e.valid and not e.rls_updated
    assert e.body_slip_angle == pytest.approx(math.atan(LR * math.tan(delta) / WHEELBASE), rel=1e-12)
    e = est.step(ImuReading(0.0, 0.0, 0.0), DriverInput(0.0, 0.0, 0.0), WheelSpeeds(0, 0, 0, 0),
                 MotorFeedback(0, 0, 0, 0))
    assert all(math.isfinite(getattr(e, f.name)) for f in dataclasses.fields(LateralEstimate))


def test_yaw_moment_from_the_motor_currents_has_the_rep103_sign(lateral_params):
    """10 A more on the right motor: (t/2) K_t dI/(G r) = 0.6 x 0.5 x 10 / 0.0575 = +52.17 N m (counter-clockwise)."""
    est = LateralEstimator(lateral_params, dt=DT)
    est.step(ImuReading(0.0, 0.0, 0.0), DriverInput(0.0, 0.0, 0.0), WheelSpeeds(80, 80, 80, 80),
             MotorFeedback(20.0, 30.0, 300.0, 300.0))
    assert est.yaw_moment == pytest.approx(0.6 * 0.5 * 10.0 / (0.25 * 0.23), rel=1e-12)


def test_sensor_offsets_are_learnt_on_a_straight_and_not_in_a_slalom(lateral_params, slalom_run):
    """3 s straight with a 0.002 rad/s gyro and -0.02 m/s^2 accelerometer offset: learnt to within 2.5 sigma of
    the learning filter's noise (first-order, gain k = 1 - exp(-dt/0.5 s): sigma = std sqrt(k / (2 - k)), i.e.
    2e-4 rad/s and 3.5e-3 m/s^2); in a slalom nothing is learnt."""
    straight = simulate(front=16000.0, rear=24000.0, speed=20.0, steering=lambda t: 0.0, duration=3.0)
    est, estimates = _run(lateral_params, with_noise(straight, seed=4, yaw_rate_std=0.003, ay_std=0.05), 20.0,
                          gyro_offset=0.002, ay_offset=-0.02)
    assert est.yaw_rate_offset == pytest.approx(0.002, abs=2.5 * 2e-4)
    assert estimates[-1].yaw_rate_offset == est.yaw_rate_offset  # published for the yaw controller's gamma
    assert est.lateral_acceleration_offset == pytest.approx(-0.02, abs=2.5 * 3.5e-3)
    est, _ = _run(lateral_params, slalom_run, 20.0, gyro_offset=0.002)
    assert est.yaw_rate_offset == 0.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, None])
@pytest.mark.parametrize("which", ["imu", "driver", "wheels", "feedback"])
def test_non_finite_or_missing_input_holds_the_last_estimate(lateral_params, slalom_run, bad, which):
    est = LateralEstimator(lateral_params, dt=DT)
    ref = LateralEstimator(lateral_params, dt=DT)
    for s in slalom_run[:400]:
        good = est.step(*_readings(s, 20.0))
        ref.step(*_readings(s, 20.0))
    imu, driver, wheels, feedback = _readings(slalom_run[400], 20.0)
    if which == "imu":
        imu = dataclasses.replace(imu, ay=bad)
    elif which == "driver":
        driver = dataclasses.replace(driver, steering_angle=bad)
    elif which == "wheels":
        wheels = dataclasses.replace(wheels, front_left=bad)
    else:
        feedback = dataclasses.replace(feedback, current_right=bad)
    held = est.step(imu, driver, wheels, feedback)
    assert not held.valid and not held.rls_updated
    assert dataclasses.replace(held, valid=True, rls_updated=good.rls_updated) == good
    for s in slalom_run[401:500]:
        assert est.step(*_readings(s, 20.0)) == ref.step(*_readings(s, 20.0))


def test_first_step_with_bad_input_gives_finite_initial_values(lateral_params):
    e = LateralEstimator(lateral_params).step(None, DriverInput(0, 0, 0), WheelSpeeds(0, 0, 0, 0), None)
    assert not e.valid
    assert e.cornering_stiffness_front == lateral_params.initial_stiffness_front
    assert all(math.isfinite(getattr(e, f.name)) for f in dataclasses.fields(LateralEstimate))


def test_reset_and_determinism(lateral_params, slalom_run):
    a, b = LateralEstimator(lateral_params, dt=DT), LateralEstimator(lateral_params, dt=DT)
    for s in slalom_run[:600]:
        assert a.step(*_readings(s, 20.0)) == b.step(*_readings(s, 20.0))
    a.reset()
    fresh = LateralEstimator(lateral_params, dt=DT)
    for s in slalom_run[:300]:
        assert a.step(*_readings(s, 20.0)) == fresh.step(*_readings(s, 20.0))


@pytest.mark.parametrize(("key", "value", "message"), [
    ("variance_min", Entry(2e8, "(N/rad)^2", "test"), r"variance_min: must be < variance_max$"),
    ("friction_min", Entry(1.5, "-", "test"), r"friction_min: must be < friction_max$"),
    ("tyre_rear_lateral_shape", Entry(2.0, "-", "test"), r"tyre_rear_lateral_shape: must be < 2\.0"),
    ("observer_pole_slip", Entry(1.0, "1/s", "test"), r"observer_pole_slip: must be < 0"),
])
def test_inconsistent_bounds_are_one_line_errors_naming_the_key(estimator_entries, key, value, message):
    entries = dict(estimator_entries)
    entries[f"lateral_estimator.{key}"] = value
    with pytest.raises(ParameterError, match=rf"^lateral_estimator\.{message}"):
        LateralEstimatorParams.from_values(entries, prefix="lateral_estimator")

"""Road-friction EKF with the nominal tyre shape (friction.py; beyond the paper)."""

from __future__ import annotations

import math

import pytest

from edtsc_estimators.friction import FrictionEKF, NominalTyre, magic_formula_peak_argument
from edtsc_plant.tyre import combined_slip_forces, magic_formula, peak_argument

DT = 0.005


def _front() -> NominalTyre:
    return NominalTyre(peak_slip_angle=0.15, shape=1.35, curvature=0.1, longitudinal_peak_slip=0.12)


def _rear() -> NominalTyre:
    return NominalTyre(peak_slip_angle=0.11, shape=1.35, curvature=0.1, longitudinal_peak_slip=0.12)


def _ekf(**kw) -> FrictionEKF:
    args = dict(front=_front(), rear=_rear(), initial_friction=1.0, initial_variance=0.09, friction_min=0.15,
                friction_max=1.2, body_slip_random_walk=0.2, friction_random_walk=0.5,
                measurement_variance_front=2500.0, measurement_variance_rear=2500.0, slip_angle_uncertainty=0.002,
                dt=DT)
    args.update(kw)
    return FrictionEKF(**args)


def test_nominal_shape_peaks_at_the_configured_slip_with_the_stated_stiffness():
    """C = 1.35, E = 0.1: u* solves u - 0.1 (u - atan u) = tan(pi / 2.7) = 2.0503; f(tan alpha*) = 1 (the peak),
    and B C = 21.8 /rad front (alpha* = 0.15 rad), 29.9 /rad rear (0.11 rad), the figures of config/tyre.yaml."""
    u = magic_formula_peak_argument(1.35, 0.1)
    assert u - 0.1 * (u - math.atan(u)) == pytest.approx(math.tan(math.pi / 2.7), rel=1e-13)
    front, rear = _front(), _rear()
    assert front.pure(math.tan(0.15))[0] == pytest.approx(1.0, abs=1e-12)
    assert front.pure(math.tan(0.15))[1] == pytest.approx(0.0, abs=1e-9)
    assert front.cornering_coefficient == pytest.approx(21.8, abs=0.05)
    assert rear.cornering_coefficient == pytest.approx(29.9, abs=0.05)
    with pytest.raises(ValueError):
        magic_formula_peak_argument(2.0, 0.1)


def test_nominal_shape_equals_the_plants_magic_formula_for_the_same_coefficients():
    """The estimator's copy (written separately) against edtsc_plant.tyre, pure and combined slip, to 1e-12."""
    tyre = _rear()
    by = peak_argument(1.35, 0.1) / math.tan(0.11)
    bx = peak_argument(1.65, 0.1) / 0.12
    assert tyre.b == pytest.approx(by, rel=1e-14)
    for tan_alpha in (-0.2, -0.05, 0.0, 1e-4, 0.03, 0.11, 0.3):
        assert tyre.pure(tan_alpha)[0] == pytest.approx(magic_formula(tan_alpha, by, 1.35, 0.1), abs=1e-12)
        for kappa in (0.0, 0.02, -0.05, 0.15):
            _, fy = combined_slip_forces(kappa, tan_alpha, 1.0, bx, 1.65, 0.1, 0.12, by, 1.35, 0.1, math.tan(0.11))
            assert tyre.lateral(tan_alpha, kappa)[0] == pytest.approx(fy, abs=1e-12)


def test_secant_ratio_is_the_plants_lateral_force_over_the_linear_one():
    """secant_ratio(tan alpha, kappa) = Fy / (B C D tan alpha) of edtsc_plant.tyre's combined-slip force (to 1e-12;
    at tan alpha = 0 the limit, from tan alpha = 1e-9); even in both slips, 1 at zero slip, in (0, 1]. The figures
    behind lateral.py's use: the linear gate's 0.015 rad gives 0.933 (the 93 % of config/estimators.yaml), and the
    dlc100 rear operating point, ~0.9 deg (0.0157 rad) with 0.4-1.9 % drive slip, 0.923-0.854."""
    tyre = _rear()
    by = peak_argument(1.35, 0.1) / math.tan(0.11)
    bx = peak_argument(1.65, 0.1) / 0.12
    for tan_alpha in (-0.2, -0.05, 1e-9, 0.004, 0.0157, 0.11, 0.3):
        for kappa in (0.0, 0.004, 0.019, -0.05, 0.15):
            _, fy = combined_slip_forces(kappa, tan_alpha, 1.0, bx, 1.65, 0.1, 0.12, by, 1.35, 0.1, math.tan(0.11))
            ratio = tyre.secant_ratio(tan_alpha, kappa)
            assert ratio == pytest.approx(fy / (by * 1.35 * tan_alpha), rel=1e-9, abs=1e-12)
            assert 0.0 < ratio <= 1.0
            assert tyre.secant_ratio(-tan_alpha, -kappa) == ratio
    assert tyre.secant_ratio(0.0, 0.0) == 1.0
    assert tyre.secant_ratio(0.015, 0.0) == pytest.approx(0.933, abs=0.0005)
    assert tyre.secant_ratio(0.0157, 0.004) == pytest.approx(0.923, abs=0.0005)
    assert tyre.secant_ratio(0.0157, 0.019) == pytest.approx(0.854, abs=0.0005)


@pytest.mark.parametrize("kappa", [0.0, 0.03, -0.08])
@pytest.mark.parametrize("tan_alpha", [-0.09, 0.004, 0.05, 0.2])
def test_slope_and_secant_of_the_combined_slip_curve(tan_alpha, kappa):
    """dg/dtan(alpha) against a central difference (1e-7 relative), and the secant g / tan(alpha)."""
    tyre = _front()
    g, slope, secant = tyre.lateral(tan_alpha, kappa)
    h = 1e-6
    numeric = (tyre.lateral(tan_alpha + h, kappa)[0] - tyre.lateral(tan_alpha - h, kappa)[0]) / (2 * h)
    assert slope == pytest.approx(numeric, rel=1e-6, abs=1e-9)
    assert secant == pytest.approx(g / tan_alpha, rel=1e-12)


def test_small_slip_limit_is_the_linear_stiffness():
    tyre = _front()
    assert tyre.lateral(0.0, 0.0) == (0.0, tyre.cornering_coefficient, tyre.cornering_coefficient)
    _, slope, secant = tyre.lateral(1e-7, 0.0)
    assert slope == pytest.approx(tyre.cornering_coefficient, rel=1e-9)
    assert secant == pytest.approx(tyre.cornering_coefficient, rel=1e-9)


def _steady_case(mu, beta, slip_front, slip_rear, kappa_left, kappa_right):
    """Axle forces [N] of a car in steady cornering, generated with the nominal MF (hand-built inputs): front axle
    load 1300 N, rear wheels 600 / 850 N (load moved to the outer wheel)."""
    front, rear = _front(), _rear()
    force_front = mu * 1300.0 * front.lateral(slip_front - beta, 0.0)[0]
    force_rear = mu * (600.0 * rear.lateral(slip_rear - beta, kappa_left)[0]
                       + 850.0 * rear.lateral(slip_rear - beta, kappa_right)[0])
    return force_front, force_rear, (slip_front, slip_rear, 1300.0, 600.0, 850.0, kappa_left, kappa_right)


def test_ekf_finds_mu_and_body_slip_from_steady_forces_near_the_limit():
    """Wet road mu = 0.5 at 85-95 % of the grip: front slip angle 0.08 rad, rear 0.035, body slip -0.01 rad, inner
    rear wheel spinning at 3 %. From the dry start (mu 1.0, beta 0) the EKF reaches mu within 0.2 % and beta within
    1e-4 rad in 0.5 s of constant forces (noise-free), and it is confident enough for the hand-over
    (sqrt(P_mu) < 0.05; its floor is set by the random walk q_mu against R)."""
    ff, fr, model_args = _steady_case(0.5, -0.01, 0.08 - 0.01, 0.035 - 0.01, 0.03, 0.0)
    ekf = _ekf()
    for _ in range(100):
        ekf.predict(0.0)
        ekf.update(ff, fr, *model_args)
    assert ekf.mu == pytest.approx(0.5, rel=2e-3)
    assert ekf.beta == pytest.approx(-0.01, abs=1e-4)
    assert math.sqrt(ekf.p_mm) < 0.05
    # the secant of the operating point reproduces the axle force in a linear model: 2 C_s tan(alpha) = F
    assert 2.0 * ekf.secant_front * (model_args[0] - ekf.beta) == pytest.approx(ff, rel=5e-3)
    assert 2.0 * ekf.secant_rear * (model_args[1] - ekf.beta) == pytest.approx(fr, rel=5e-3)


def test_ekf_learns_little_about_mu_in_the_linear_region():
    """Dry road at 0.1 g (slip angles 0.4 / 0.15 deg): the forces barely depend on mu and beta separately, the
    slip-angle uncertainty dominates R, and sqrt(P_mu) stays above the 0.05 hand-over level."""
    ff, fr, model_args = _steady_case(1.0, 0.001, 0.008, 0.0035, 0.0, 0.0)
    ekf = _ekf(initial_friction=0.8)
    for _ in range(400):
        ekf.predict(0.0)
        ekf.update(ff, fr, *model_args)
    assert math.sqrt(ekf.p_mm) > 0.05


def test_covariance_is_bounded_and_mu_projected():
    ekf = _ekf()
    for _ in range(10000):
        ekf.predict(0.0)
    assert ekf.p_mm == 0.09 and ekf.p_bb == pytest.approx(0.01)
    assert abs(ekf.p_bm) <= math.sqrt(ekf.p_bb * ekf.p_mm)
    ff, fr, model_args = _steady_case(0.5, 0.0, 0.07, 0.03, 0.0, 0.0)
    for _ in range(200):
        ekf.predict(0.0)
        ekf.update(50.0 * ff, 50.0 * fr, *model_args)  # forces no road can give
        assert 0.15 <= ekf.mu <= 1.2 and abs(ekf.beta) <= 0.5
        assert math.isfinite(ekf.p_bb + ekf.p_bm + ekf.p_mm) and ekf.p_bb > 0.0 and ekf.p_mm > 0.0

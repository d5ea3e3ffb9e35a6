"""Estimator accuracy in closed loop (issue 12, section 2): the cores of the node graph around the plant, modes off
(the differential action alone) and fis, seed 1, against /sim/ground_truth (estimator_closed_loop_runs.py).

Targets: median stiffness error over the run's second half below 10 %, body slip RMS error below 0.5 deg. Before
the observer's tyre relaxation (lateral.py, BodySlipObserver) the track read 13.8 / 15.8 % (off) and 14.1 /
16.3 % (fis). Also asserted where it holds: eq. 24 with the estimated stiffnesses (and the true speed and
steering) within 10 % of the baseline's yaw-rate error RMS of the ground-truth reference, the estimator's share of
the yaw controller's reference error, and the issue's criterion itself: the yaw controller's own reference
(/control/yaw, with its speed from the torque observer) within 10 % of that RMS, on track, dlc40 and skidpad
off, and since the yaw controller's observer blend (2026-12-17, docs/CONTROL_DESIGN.md section 15) skidpad fis
too (27 / 24 % before it). Not asserted because not met (docs/ESTIMATOR_ACCURACY.md, 2026-12-16 evening, with
the numbers): both reference figures on dlc100 (17.4 / 12.9 %: a 1 % C_f error is 10.6 % there), mu_jump
(17-25 %: the wet stiffness is not found), sine_dwell (16-22 %: the controller's friction bound |gamma_des| <=
mu g / v, which the ground truth's eq. 24 has not; 1-3 % without it), sine_dwell fis body slip (0.73 deg at
9 deg of body slip), and the runs where the car spins (mode off on sine_dwell and mu_jump, split_mu in both
modes), where no bicycle-model estimate is meaningful. Each run takes 5-25 s: @pytest.mark.long.
"""

from __future__ import annotations

import pytest
from estimator_closed_loop_runs import (
    body_slip_rms_error_deg,
    estimated_stiffness_reference_error_rms,
    reference_error_rms,
    run_closed_loop,
    second_half_median_stiffness_errors,
    yaw_rate_error_rms,
)

CASES = [(s, m) for s in ("track", "dlc40", "dlc100", "skidpad") for m in ("off", "fis")]
_baselines: dict[str, float] = {}


def _baseline_yaw_rate_error(scenario: str) -> float:
    if scenario not in _baselines:
        _baselines[scenario] = yaw_rate_error_rms(run_closed_loop(scenario, "off"))
    return _baselines[scenario]


@pytest.mark.long
@pytest.mark.parametrize(("scenario", "mode"), CASES)
def test_closed_loop_stiffnesses_and_body_slip_meet_the_targets(scenario, mode):
    """Measured (front / rear median, body slip RMS): track 3.4 / 3.3 %, 0.05 deg (off), 2.9 / 2.6 %, 0.05 deg
    (fis); dlc40 1.0 / 0.2 % (off), 1.1 / 0.3 % (fis); dlc100 2.1 / 3.9 %, 2.2 / 4.0 %; skidpad 4.0 / 5.5 %,
    3.6 / 3.7 % (0.19 / 0.16 deg). The fis figures with the observer blend of 2026-12-17."""
    run = run_closed_loop(scenario, mode)
    assert run.valid.all()
    assert (second_half_median_stiffness_errors(run) < 0.10).all()
    assert body_slip_rms_error_deg(run) < 0.5


CRITERION_MET = [("track", "off"), ("track", "fis"), ("dlc40", "off"), ("dlc40", "fis"), ("skidpad", "off"),
                 ("skidpad", "fis")]


@pytest.mark.long
@pytest.mark.parametrize(("scenario", "mode"), CRITERION_MET)
def test_reference_from_the_estimated_stiffnesses_is_within_a_tenth_of_the_baseline_error(scenario, mode):
    """Eq. 24 with the estimated stiffnesses against the ground truth's (both with the true speed and steering):
    measured 6.4 / 6.3 % (track off / fis), 2.1 / 2.1 % (dlc40), 3.4 / 8.6 % (skidpad) of the baseline's yaw-rate
    error RMS; before the relaxation fix track read 9.9 %, skidpad fis 27 % before the observer blend."""
    run = run_closed_loop(scenario, mode)
    assert estimated_stiffness_reference_error_rms(run) <= 0.10 * _baseline_yaw_rate_error(scenario)


@pytest.mark.long
@pytest.mark.parametrize(("scenario", "mode"), CRITERION_MET)
def test_yaw_controllers_reference_is_within_a_tenth_of_the_baseline_error(scenario, mode):
    """The issue's criterion on the yaw controller's own gamma_des (/control/yaw: eq. 24 with the estimated
    stiffnesses, the torque observer's speed, the friction bound) against the ground truth's, seed 1: measured
    7.1 / 6.6 % (track off / fis), 1.9 / 2.2 % (dlc40), 5.7 / 6.1 % (skidpad) of the baseline's yaw-rate error
    RMS; with the front wheels' speed, before, track read 22-23 % and skidpad 36-38 %; skidpad fis 24 % before the
    observer blend."""
    run = run_closed_loop(scenario, mode)
    assert reference_error_rms(run) <= 0.10 * _baseline_yaw_rate_error(scenario)

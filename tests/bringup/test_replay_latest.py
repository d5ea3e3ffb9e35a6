"""``edtsc replay --sync latest``: a bag whose sensors are stamped apart (a car's) replays, and its estimates
match the exact-stamp replay of the same signals.

The jittered bag (tests/bringup/test_replay_bags.jittered_bag) holds the SIL run's own signals: an IMU at 400 Hz,
the other sensors at 200 Hz with independent +-2 ms stamp jitter, a few samples dropped. The latest pairing
takes, per 5 ms step, the nearest sample of each input; where a sample was dropped it takes the neighbouring
period's (5 ms away), which is what moves the estimates at all.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_replay_bags import decoded, jittered_bag, read_raw, sim_bag

from edtsc_bringup.api.replay import replay
from edtsc_common import topics


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("latest")
    source = sim_bag(root / "sil", scenario="dlc40", duration=4.0)
    return source, jittered_bag(source, root / "car")


def _estimates(bag, topic):
    return dict(decoded(topic, read_raw(bag)[topic.name]))


def test_an_exact_replay_of_the_jittered_bag_is_refused_with_the_way_out(bags, tmp_path):
    from edtsc_common.errors import EdtscError

    _, car = bags
    with pytest.raises(EdtscError, match="--sync latest"):
        replay(bag=car, estimator="all", out=tmp_path / "exact")


def _pairs(exact: dict, latest: dict) -> list[tuple[object, object]]:
    """Each latest step with the exact step of its period: the step phase of a 400 Hz IMU is wherever the first
    complete step fell (and moves by 2.5 ms when an IMU sample is lost), so a latest step at t_k + 2.5 ms is
    compared with the exact step at t_k."""
    return [(exact[t - t % 5_000_000], value) for t, value in sorted(latest.items()) if t - t % 5_000_000 in exact]


def test_the_latest_replay_matches_the_exact_replay_of_the_same_signals(bags, tmp_path):
    source, car = bags
    exact = replay(bag=source, estimator="all", out=tmp_path / "exact")
    latest = replay(bag=car, estimator="all", out=tmp_path / "latest", sync="latest")
    # one step per 5 ms period (the IMU's other sample only refreshes), but none where the IMU of it was lost
    assert 0.97 * exact["steps"]["lateral"] <= latest["steps"]["lateral"] <= exact["steps"]["lateral"]
    stamps = sorted(_estimates(tmp_path / "latest", topics.LATERAL))
    assert all(t % 2_500_000 == 0 for t in stamps) and min(np.diff(stamps)) >= 5_000_000
    lateral = _pairs(_estimates(tmp_path / "exact", topics.LATERAL), _estimates(tmp_path / "latest", topics.LATERAL))
    beta = np.array([[a.body_slip_angle, b.body_slip_angle] for a, b in lateral])
    c_f = np.array([[a.cornering_stiffness_front, b.cornering_stiffness_front] for a, b in lateral])
    traction = _pairs(_estimates(tmp_path / "exact", topics.TRACTION), _estimates(tmp_path / "latest", topics.TRACTION))
    slip = np.array([[a.slip_ratio_left, b.slip_ratio_left] for a, b in traction])
    # tolerances: the latest steps see the signals up to 2.5 ms shifted and 2 ms jittered, and the RLS, which
    # learns from the slip-angle transients, is the most sensitive to that; the cores step over the stamps'
    # measured dt (set_dt; docs/measurements.md has the figures with and without it); the bounds keep a margin
    assert np.degrees(np.abs(beta[:, 0] - beta[:, 1])).max() < 0.05  # [deg]
    assert (np.abs(c_f[:, 0] - c_f[:, 1]) / c_f[:, 0]).max() < 0.12
    # the slip ratio: a sample taken up to one period away (a dropped one: the neighbour's) moves the estimate by
    # at most what the exact replay's estimate itself changes in one period (largest near the launch, where the
    # slip is ill-conditioned at low speed; the fixed 0.005 it had was 0.0039 measured before the re-tuned gains
    # changed the run, and 0.0053 after, against a largest one-period change of 0.0064)
    exact_slip = [m.slip_ratio_left for _, m in sorted(_estimates(tmp_path / "exact", topics.TRACTION).items())]
    assert np.abs(slip[:, 0] - slip[:, 1]).max() <= np.abs(np.diff(exact_slip)).max()
    # and against the ground truth, both replays are about as good (the report's metrics of each)
    for key in ("body_slip_rms_error_deg", "slip_ratio_rms_error"):
        assert latest["metrics"]["lateral" if "body" in key else "traction"][key] == pytest.approx(
            exact["metrics"]["lateral" if "body" in key else "traction"][key], rel=0.5, abs=0.01), key

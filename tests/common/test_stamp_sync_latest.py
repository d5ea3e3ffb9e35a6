"""Policy latest: the IMU triggers, the newest sample of each other input is taken, stale steps are counted."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from edtsc_common.stamp_sync import StampSynchronizer

MS = 1_000_000


def _sync(**kwargs) -> StampSynchronizer:
    return StampSynchronizer(["imu", "wheels", "driver"], ["lateral"], policy="latest", max_age=10 * MS,
                             min_period=int(3.75 * MS), max_dt=20 * MS, **kwargs)


def test_a_400_hz_imu_drives_steps_at_the_200_hz_control_rate_with_the_newest_samples():
    sync = _sync()
    steps = []
    for k in range(40):  # 200 Hz wheels and driver stamped 1-2 ms apart from a 400 Hz IMU
        t = k * 5 * MS
        sync.add("wheels", t + 1 * MS, ("w", k))
        sync.add("driver", t - 2 * MS, ("d", k))
        steps += sync.add("imu", t + 2 * MS, ("i", 2 * k))
        steps += sync.add("imu", t + int(4.5 * MS), ("i", 2 * k + 1))
    assert len(steps) == 40  # one step per 5 ms: the IMU sample 2.5 ms after a step only refreshes
    assert [s.stamp for s in steps] == [k * 5 * MS + 2 * MS for k in range(40)]
    assert steps[7].values == {"imu": ("i", 14), "wheels": ("w", 7), "driver": ("d", 7), "lateral": None}
    assert steps[0].dt is None and all(s.dt == pytest.approx(0.005) for s in steps[1:])


def test_a_stale_input_stops_the_step_and_is_counted_per_input():
    sync = _sync()
    sync.add("wheels", 0, "w0")
    sync.add("driver", 0, "d0")
    assert len(sync.add("imu", 1 * MS, "i0")) == 1
    # the wheels stop; 15 ms later their newest sample is 15 ms old (> 10 ms): no step, counted
    sync.add("driver", 15 * MS, "d1")
    assert sync.add("imu", 15 * MS, "i1") == []
    assert sync.stale_steps["wheels"] == 1 and sync.stale_steps["driver"] == 0 and sync.dropped_steps == 1
    sync.add("wheels", 19 * MS, "w1")  # back: the next trigger computes again
    assert [s.values["wheels"] for s in sync.add("imu", 20 * MS, "i2")] == ["w1"]


def test_a_lost_previous_step_input_gives_none_instead_of_stalling():
    sync = _sync()
    sync.add("lateral", 0, "lat0")  # the estimate of the period before (stamped before the trigger)
    sync.add("wheels", 5 * MS, "w")
    sync.add("driver", 5 * MS, "d")
    sync.add("lateral", 5 * MS, "lat1")  # this period's own estimate is not a previous-step input
    assert sync.add("imu", 5 * MS, "i")[0].values["lateral"] == "lat0"
    for k in range(2, 6):  # the lateral estimator died after that
        t = k * 5 * MS
        sync.add("wheels", t, "w")
        sync.add("driver", t, "d")
        step = sync.add("imu", t, "i")[0]
    assert step.values["lateral"] is None  # 20 ms old: stale, and the step is still computed
    assert sync.stale_steps["lateral"] >= 1


def test_a_node_behind_the_clock_pairs_the_trigger_with_the_samples_of_its_own_period():
    sync = _sync()
    for k in range(4):  # the wheels and the driver ran 15 ms ahead of the trigger's arrival
        sync.add("wheels", k * 5 * MS + 1 * MS, ("w", k))
        sync.add("driver", k * 5 * MS - 1 * MS, ("d", k))
    step = sync.add("imu", 0, "i0")[0]
    assert step.values["wheels"] == ("w", 0) and step.values["driver"] == ("d", 0)


def test_dt_is_bounded_after_a_gap_and_an_older_sample_arriving_late_is_ignored():
    sync = _sync()
    sync.add("wheels", 0, "w0")
    sync.add("driver", 0, "d0")
    sync.add("imu", 0, "i0")
    sync.add("wheels", 100 * MS, "w1")
    sync.add("wheels", 99 * MS, "w-late")  # reordered by the network: older than the one held
    sync.add("driver", 100 * MS, "d1")
    step = sync.add("imu", 100 * MS, "i1")[0]
    assert step.dt == pytest.approx(0.020) and step.values["wheels"] == "w1"


def test_the_trigger_must_be_an_input():
    with pytest.raises(ValueError, match="trigger"):
        StampSynchronizer(["wheels"], policy="latest", trigger="imu")


@settings(max_examples=400, deadline=None)
@given(st.lists(st.integers(0, 60), max_size=32), st.integers(-10, 70))
def test_the_nearest_sample_is_mins_choice_newer_on_a_tie_first_received_of_equal_stamps(offsets, stamp):
    from edtsc_common.stamp_sync import nearest_sample

    stamps = sorted(offsets)  # ascending, duplicates allowed: what the history keeps
    history = [(s, index) for index, s in enumerate(stamps)]  # the value tells samples of one stamp apart
    expected = min(history, key=lambda s: (abs(s[0] - stamp), -s[0]), default=None)
    assert nearest_sample(history, stamp) == expected

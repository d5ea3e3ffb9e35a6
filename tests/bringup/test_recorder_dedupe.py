"""The recorder's per-step de-duplication (recorder_node.RecentMessages): a byte-identical re-send of a stamp (the
plant re-sends step 0 until the graph is matched) is written once; a different message of the same stamp (a second
publisher's command, the ``foreign.command`` fault) is written too, before or after later stamps arrived."""

from __future__ import annotations

from edtsc_bringup.recorder_node import RecentMessages

STEP = 5_000_000  # [ns]


def test_a_byte_identical_resend_is_dropped_and_a_second_publishers_message_kept() -> None:
    seen = RecentMessages()
    assert seen.first(0, b"plant step 0")
    assert not seen.first(0, b"plant step 0")  # the plant's re-send
    assert seen.first(0, b"foreign step 0")  # same stamp, other bytes: another publisher's
    assert not seen.first(0, b"foreign step 0")
    assert seen.first(STEP, b"plant step 0")  # same bytes, another stamp


def test_a_late_message_of_an_earlier_stamp_is_kept() -> None:
    seen = RecentMessages(window=4)
    for k in range(3):
        assert seen.first(k * STEP, b"integrator %d" % k)
    assert seen.first(0, b"foreign 0")  # arrived after steps 1 and 2: still recorded
    assert not seen.first(STEP, b"integrator 1")


def test_memory_is_bounded_by_the_window() -> None:
    seen = RecentMessages(window=4)
    for k in range(100):
        assert seen.first(k * STEP, b"m")
    assert len(seen._by_stamp) == 4
    assert seen.first(0, b"m")  # forgotten: older than the window (no re-send comes that late)

"""BackgroundPublisher: every queued message is published, in order, before flush() returns."""

from __future__ import annotations

import threading

from edtsc_common.ros_node import BackgroundPublisher


class _RecordingPublisher:
    def __init__(self) -> None:
        self.sent: list[bytes] = []
        self.threads: set[str] = set()

    def publish(self, data: bytes) -> None:
        self.sent.append(data)
        self.threads.add(threading.current_thread().name)


def test_flush_returns_after_everything_queued_is_published_in_order_off_the_calling_thread():
    first, second = _RecordingPublisher(), _RecordingPublisher()
    background = BackgroundPublisher(niceness=0)
    for i in range(2000):
        background.publish(first if i % 2 else second, i.to_bytes(2, "little"))
    background.flush()
    assert [int.from_bytes(b, "little") for b in first.sent] == list(range(1, 2000, 2))
    assert [int.from_bytes(b, "little") for b in second.sent] == list(range(0, 2000, 2))
    assert first.threads == second.threads == {"background-publisher"}


class _BrokenPublisher:
    def publish(self, data: bytes) -> None:
        raise RuntimeError("publisher destroyed")


def test_a_failing_publish_drops_that_message_and_the_rest_still_go_out():
    good = _RecordingPublisher()
    background = BackgroundPublisher(niceness=0)
    background.publish(_BrokenPublisher(), b"lost")
    background.publish(good, b"kept")
    assert background.flush(timeout=5.0)
    assert good.sent == [b"kept"]

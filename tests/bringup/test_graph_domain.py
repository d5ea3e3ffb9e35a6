"""Parallel graph runs never share a ROS_DOMAIN_ID (they would record each other's messages)."""

from __future__ import annotations

import contextlib

from edtsc_bringup.api.graph import reserved_domain_id


def test_runs_at_the_same_time_get_different_domains_and_a_finished_run_frees_its_own():
    with contextlib.ExitStack() as stack:
        held = [stack.enter_context(reserved_domain_id()) for _ in range(5)]
        assert len(set(held)) == 5
        assert all(1 <= d <= 100 for d in held)
    with reserved_domain_id() as again:
        assert again == held[0]  # released on exit, so the first choice is free again

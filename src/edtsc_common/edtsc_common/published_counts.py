"""What each publisher of a ROS run published, per topic, for the bag's ``edtsc.published`` (issue 15). No rclpy.

The in-process engine counts every message where it hands it to the bag. In the ROS graph each publishing process
counts its own: the plant, each core node, the fault relay (only the killed node's outputs it forwards: those are
what the recorder records from it; the plant's faulted topics are recorded from the plant's raw topics) and the
foreign publisher. Each writes its counts to its own file when it ends (:meth:`PublishedCounts.write`, atomic);
the SIL launcher ends them once the plant is done, and the recorder waits for the files before it closes the bag and
writes their union (:func:`merge`) into the metadata. The matrix compares that with the MCAP's records.

Counted: the per-step contract topics, one per publish call, except the plant's re-sends of step 0 while the graph
matches (byte-identical copies every receiver and the recorder drop: not a message of their own). Not counted:
/diagnostics, which has publishers outside the graph's nodes (the launcher) and statuses that go out on wall-clock
timers after the recording ends.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

__all__ = ["PublishedCounts", "merge"]


class PublishedCounts:
    """One node's published messages per topic.

    Parameters
    ----------
    node : str
        The publisher's name in ``edtsc.published`` (the node name).
    """

    def __init__(self, node: str) -> None:
        self.node = node
        self.counts: dict[str, int] = {}

    def add(self, topic: str, n: int = 1) -> None:
        """``n`` more messages published on ``topic``."""
        self.counts[topic] = self.counts.get(topic, 0) + n

    def write(self, path: Path | str) -> None:
        """``{"node": ..., "published": {topic: count}}`` as JSON at ``path``, atomically (a reader never sees half
        a file)."""
        path = Path(path)
        temporary = path.with_name(path.name + ".tmp")
        temporary.write_text(json.dumps({"node": self.node, "published": dict(sorted(self.counts.items()))}))
        os.replace(temporary, path)


def merge(paths: Iterable[Path | str]) -> tuple[dict[str, dict[str, int]], list[str]]:
    """({topic: {node: count}} of the count files in ``paths`` that exist, [the paths that do not])."""
    out: dict[str, dict[str, int]] = {}
    missing = []
    for path in paths:
        path = Path(path)
        if not path.is_file():
            missing.append(str(path))
            continue
        data = json.loads(path.read_text())
        for topic, count in data["published"].items():
            out.setdefault(topic, {})[data["node"]] = int(count)
    return {t: dict(sorted(p.items())) for t, p in sorted(out.items())}, missing

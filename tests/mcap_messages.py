"""Test helper (no test here): a bag's messages decoded by the mcap library, independently of the project's
bagio reader, and flattened to comparable field paths."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def read_decoded(bag: Path) -> dict[str, list]:
    """{topic: [(log_time [ns], decoded message)]} of the bag's one .mcap file, in file order."""
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 1, files
    out: dict[str, list] = defaultdict(list)
    with open(files[0], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            out[channel.topic].append((message.log_time, decoded))
    return out


def fields(msg, prefix: str = "") -> dict[str, object]:
    """Flatten a decoded message into path -> value (sequences as tuples)."""
    out: dict[str, object] = {}
    for name in getattr(msg, "__slots__", ()) or vars(msg):
        value = getattr(msg, name)
        key = f"{prefix}{name}"
        if hasattr(value, "__slots__") or hasattr(value, "__dict__"):
            out.update(fields(value, key + "."))
        elif isinstance(value, (list, tuple)):
            out[key] = tuple(fields(v) if hasattr(v, "__slots__") else v for v in value)
        else:
            out[key] = value
    return out

"""The engine's fast CDR serialisers produce rclpy's encoding for every contract message type.

Compared as decoded messages plus equal length, not raw bytes: rclpy leaves alignment padding uninitialised
(seen here: 0xf44c in the pad after header.frame_id), so its bytes are not a reproducible reference; ours pads
with zeros, which keeps the engine's bags reproducible byte for byte.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from ros_messages import to_msg

from edtsc_common import signals, topics
from edtsc_common.cdr import FastDeserializer, FastSerializer
from edtsc_common.ros_node import message_class

SIGNAL_TOPICS = [t for t in topics.ALL if t.signal is not None]


_INT_RANGES = {"uint8": 2**8}  # message field type -> exclusive upper bound (default: 2**40, the uint64 steps)


def _random_value(cls: type, rng: np.random.Generator, msg_fields: dict[str, str] | None = None):
    kwargs = {}
    for f in dataclasses.fields(cls):  # annotations are strings (from __future__ import annotations)
        if f.type == "bool":
            kwargs[f.name] = bool(rng.integers(0, 2))
        elif f.type == "int":
            kwargs[f.name] = int(rng.integers(0, _INT_RANGES.get((msg_fields or {}).get(f.name, ""), 2**40)))
        elif "bool" in str(f.type):
            kwargs[f.name] = tuple(bool(x) for x in rng.integers(0, 2, size=2))
        elif "tuple" in str(f.type):
            n = 4 if "float, float, float, float" in str(f.type) else 2
            kwargs[f.name] = tuple(float(x) for x in rng.normal(size=n) * 100)
        else:
            kwargs[f.name] = float(rng.normal() * 100)
    return cls(**kwargs)


@pytest.mark.parametrize("topic", SIGNAL_TOPICS, ids=[t.name for t in SIGNAL_TOPICS])
@pytest.mark.parametrize("frame_id", ["base_link", "map"])
def test_fast_serializer_matches_rclpy_byte_for_byte(topic: topics.Topic, frame_id: str) -> None:
    rng = np.random.default_rng(7)
    serializer = FastSerializer(topic, frame_id=frame_id)
    cls = message_class(topic.msgtype)
    for stamp in (0, 5_000_000, 123_456_789_000):
        value = _random_value(topic.signal, rng, cls.get_fields_and_field_types())
        expected = serialize_message(to_msg(value, cls, stamp, frame_id=frame_id))
        ours = serializer.serialize(stamp, value)
        assert len(ours) == len(expected)
        assert deserialize_message(ours, cls) == deserialize_message(expected, cls)
        assert serializer.serialize(stamp, value) == ours  # deterministic, padding included


def test_fast_serialized_imu_decodes_to_the_reading() -> None:
    from sensor_msgs.msg import Imu

    raw = FastSerializer(topics.IMU).serialize(10_000_000, signals.ImuReading(yaw_rate=0.5, ax=1.5, ay=-2.0))
    msg = deserialize_message(raw, Imu)
    assert (msg.angular_velocity.z, msg.linear_acceleration.x, msg.linear_acceleration.y) == (0.5, 1.5, -2.0)
    assert msg.orientation_covariance[0] == -1.0 and msg.header.stamp.nanosec == 10_000_000


@pytest.mark.parametrize("topic", SIGNAL_TOPICS, ids=[t.name for t in SIGNAL_TOPICS])
@pytest.mark.parametrize("frame_id", ["base_link", "map", "a_real_car_imu_frame"])
def test_fast_deserializer_reads_rclpy_bytes_back_to_the_same_value(topic: topics.Topic, frame_id: str) -> None:
    rng = np.random.default_rng(11)
    deserializer = FastDeserializer(topic)
    cls = message_class(topic.msgtype)
    for stamp in (0, 5_000_000, 987_654_321_000):
        value = _random_value(topic.signal, rng, cls.get_fields_and_field_types())
        raw = serialize_message(to_msg(value, cls, stamp, frame_id=frame_id))
        assert deserializer.deserialize(raw) == (stamp, value)


@pytest.mark.parametrize("token", [0, 1, 2**63 - 1, 2**64 - 1])  # 2**64 - 1: a foreign uint64 beyond our int64 range
def test_the_motor_commands_run_token_is_a_full_uint64_on_the_wire(token: int) -> None:
    cls = message_class(topics.VOLTAGE.msgtype)
    value = signals.MotorVoltage(left=12.5, right=-3.25, run_token=token)
    raw = FastSerializer(topics.VOLTAGE).serialize(5_000_000, value)
    assert deserialize_message(raw, cls).run_token == token
    assert FastDeserializer(topics.VOLTAGE).deserialize(serialize_message(to_msg(value, cls, 5_000_000))) == (
        5_000_000, value)

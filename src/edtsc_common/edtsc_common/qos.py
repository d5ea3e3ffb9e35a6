"""QoS profiles per topic role, for the two deployments: the lossless lockstep SIL and a car (``qos.profile``).

DDS matches a subscription to a publisher only if the publisher offers at least what the subscription requests:
a VOLATILE publisher never matches a TRANSIENT_LOCAL subscription, a BEST_EFFORT publisher never matches a
RELIABLE subscription (../shared/ros-jazzy-on-pypi.md; the ROS 2 QoS compatibility table). So:

``car`` (the default of a bare ``ros2 run``)
    - sensor inputs (IMU, wheel speeds, motor feedback, driver input) are *subscribed* best effort, volatile,
      keep last 5: REP 2003's sensor-data profile (``qos_profile_sensor_data``), which matches a driver's
      best-effort or reliable volatile publisher and ``ros2 bag play``'s reliable volatile replay alike;
    - internal estimates and controls (``/estimation/*``, ``/control/*``): reliable, volatile, keep last 10
      (nothing stale is replayed to a restarted node: a restarted estimator starts from fresh samples); their
      publishers keep the last 1000 for retransmission, so that a reader that lags (a bag recorder on a busy
      computer) still gets every sample: a volatile writer's history serves only readers already matched, and a
      shallow reader still keeps only its newest few. With keep last 10 a recorder 50 ms behind lost samples
      (the soak test, docs/measurements.md);
    - the motor command: reliable, keep last 1, with a deadline of two control periods (an inverter driver can
      watch the deadline event: a command older than that is a fault, issue 15's fallback window).
``lockstep`` (chosen by the launcher for the SIL)
    every per-step topic reliable, transient local, keep last 1000, as the lockstep graph has always run: nothing
    may be dropped and an endpoint that matches a moment late still receives the first steps.

Publishers use the profile of their topic's role too, except that a sensor topic's *publisher* (the plant or a
bag player) is reliable: a reliable writer serves best-effort and reliable readers both.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from edtsc_common import topics
from edtsc_common.errors import ParameterError
from edtsc_common.run import CONTROL_PERIOD

__all__ = ["ANY_PROFILE_LOSSLESS_QOS", "PROFILES", "Role", "profile_of", "publisher_qos", "role_of", "subscription_qos"]

PROFILES = ("lockstep", "car")
Role = str  # "sensor" | "internal" | "command"

SENSOR_TOPICS = frozenset(t.name for t in (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER))
COMMAND_TOPICS = frozenset({topics.VOLTAGE.name, topics.CURRENT.name})  # the motor set-points, either interface

LOCKSTEP_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
SENSOR_SUBSCRIPTION_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                                     depth=5, durability=DurabilityPolicy.VOLATILE)
# deep, as INTERNAL_PUBLISHER_QOS: a reliable reader that lags (the realtime SIL's recorder on a loaded host) is
# resent what it missed from this history; with depth 5 it lost ~90 consecutive samples of every plant topic when
# it fell 0.45 s behind. Best-effort readers (the core nodes') are not affected, and KEEP_LAST never blocks
SENSOR_PUBLISHER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                  depth=1000, durability=DurabilityPolicy.VOLATILE)
INTERNAL_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=10,
                          durability=DurabilityPolicy.VOLATILE)
INTERNAL_PUBLISHER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                    depth=1000, durability=DurabilityPolicy.VOLATILE)
COMMAND_DEADLINE = Duration(nanoseconds=round(2 * CONTROL_PERIOD * 1e9))
COMMAND_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.VOLATILE, deadline=COMMAND_DEADLINE)


# A deep reliable volatile subscription: matches the publishers of either profile (volatile requested <= transient
# local offered) without losing a step; the lockstep player listens for the nodes' answers with it
ANY_PROFILE_LOSSLESS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                                      depth=1000, durability=DurabilityPolicy.VOLATILE)


def profile_of(values) -> str:
    """``qos.profile`` of a node's parameter values, checked (a bad value is a one-line ParameterError)."""
    profile = values["qos.profile"]
    if profile not in PROFILES:
        raise ParameterError(f"qos.profile: must be one of {', '.join(PROFILES)}, got {profile!r}")
    return profile


def role_of(topic_name: str) -> Role:
    """The role of a topic: ``sensor``, ``command`` or ``internal`` (everything else the stack exchanges)."""
    if topic_name in SENSOR_TOPICS:
        return "sensor"
    if topic_name in COMMAND_TOPICS:
        return "command"
    return "internal"


def _check(profile: str) -> None:
    if profile not in PROFILES:
        raise ValueError(f"qos.profile must be one of {', '.join(PROFILES)}, got {profile!r}")


def subscription_qos(topic_name: str, profile: str) -> QoSProfile:
    """The QoS a node subscribes ``topic_name`` with under ``profile`` (``lockstep`` or ``car``)."""
    _check(profile)
    if profile == "lockstep":
        return LOCKSTEP_QOS
    return {"sensor": SENSOR_SUBSCRIPTION_QOS, "command": COMMAND_QOS, "internal": INTERNAL_QOS}[role_of(topic_name)]


def publisher_qos(topic_name: str, profile: str) -> QoSProfile:
    """The QoS a node publishes ``topic_name`` with under ``profile``."""
    _check(profile)
    if profile == "lockstep":
        return LOCKSTEP_QOS
    return {"sensor": SENSOR_PUBLISHER_QOS, "command": COMMAND_QOS, "internal": INTERNAL_PUBLISHER_QOS}[
        role_of(topic_name)]

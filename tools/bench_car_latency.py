"""Where the latency of the car-facing stack goes, hop by hop (issue 14's "95 % within 5 ms" target).

Starts the five estimator and controller executables bare (as ``ros2 run`` does, the car's defaults), or the
composed ``edtsc_stack`` (``--stack``), plays a car as tests/car/test_tried_as_a_car.py does (IMU at 200 Hz with
the sensor-data QoS, the other sensors stamped independently with +-2 ms of jitter) and records, per IMU sample,
the wall-clock arrival at this process of every chain output stamped with that sample: the two estimates, the two
controls and the command. Prints per topic the median and 95th percentile of (arrival - IMU publish) [ms], the
share of samples answered at all and within 5 ms, and the ratio of the command's median to the first hop's.

A measurement, not a test (wall clock; the figures go in docs/measurements.md):

    source env.sh && python tools/bench_car_latency.py [--stack] [--seconds 8]
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from edtsc_bringup.api.graph import executable_path
from edtsc_common import signals, topics
from edtsc_common.cdr import FastDeserializer, FastSerializer
from edtsc_common.node_specs import core_nodes
from edtsc_common.topics import message_class

RATE = 200.0
CHAIN = (topics.LATERAL, topics.TRACTION, topics.YAW, topics.SLIP, topics.VOLTAGE)


class Car(Node):
    def __init__(self) -> None:
        super().__init__("car_latency_bench")
        reliable = QoSProfile(depth=10)
        self.pubs = {t.name: self.create_publisher(message_class(t.msgtype), t.name,
                                                   qos_profile_sensor_data if t is topics.IMU else reliable)
                     for t in (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER)}
        self.pack = {name: FastSerializer(topics.BY_NAME[name]).serialize for name in self.pubs}
        self.arrivals: dict[str, dict[int, int]] = {t.name: {} for t in CHAIN}
        for topic in CHAIN:
            read = FastDeserializer(topic).deserialize
            self.create_subscription(message_class(topic.msgtype), topic.name, self._recorder(topic.name, read),
                                     reliable, raw=True)

    def _recorder(self, name, read):
        def record(raw: bytes) -> None:
            now = time.monotonic_ns()
            stamp, _ = read(raw)
            self.arrivals[name].setdefault(stamp, now)
        return record

    def publish(self, t: float, stamp: int, rng: random.Random) -> int:
        w, gamma = 10.0 / 0.23, (0.32 if t > 2.0 else 0.0)
        send = time.monotonic_ns()
        self.pubs[topics.IMU.name].publish(self.pack[topics.IMU.name](stamp, signals.ImuReading(gamma, 0.0, 10 * gamma)))
        for name, value in ((topics.WHEELS.name, signals.WheelSpeeds(w, w, w, w)),
                            (topics.MOTOR_FEEDBACK.name, signals.MotorFeedback(5.0, 5.0, w / 0.25, w / 0.25)),
                            (topics.DRIVER.name, signals.DriverInput(0.05 if t > 2.0 else 0.0, 0.05, 0.4 * w / 0.25))):
            self.pubs[name].publish(self.pack[name](stamp + rng.randint(-2_000_000, 2_000_000), value))
        return send


def _start(stack: bool, env: dict, logs: Path) -> list[subprocess.Popen]:
    specs = [("edtsc_bringup", "edtsc_stack")] if stack else [(s.package, s.executable) for s in core_nodes()]
    out = []
    for package, executable in specs:
        with open(logs / f"{executable}.log", "wb") as log:
            out.append(subprocess.Popen([str(executable_path(package, executable))], env=env, stdout=log,
                                        stderr=subprocess.STDOUT))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stack", action="store_true", help="the composed edtsc_stack instead of five processes")
    parser.add_argument("--seconds", type=float, default=8.0)
    args = parser.parse_args()
    domain = 30 + os.getpid() % 30
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    logs = Path(tempfile.mkdtemp(prefix="car-latency-"))
    processes = _start(args.stack, dict(os.environ), logs)
    rclpy.init()
    car = Car()
    try:
        deadline = time.monotonic() + 120
        readers = 1 if args.stack else 2  # the composed stack reads each sensor once (its bus bridge)
        while (car.count_publishers(topics.VOLTAGE.name) < 1
               or car.pubs[topics.IMU.name].get_subscription_count() < readers):
            rclpy.spin_once(car, timeout_sec=0.1)
            if time.monotonic() > deadline:
                raise SystemExit(f"stack not up; logs in {logs}")
        time.sleep(2.0)
        rng, sent = random.Random(7), {}
        period, started, first = 1.0 / RATE, time.monotonic(), time.time_ns()
        for k in range(round(args.seconds * RATE)):
            while time.monotonic() < started + k * period:
                rclpy.spin_once(car, timeout_sec=max(0.0, started + k * period - time.monotonic()))
            stamp = first + round(k * period * 1e9)
            sent[stamp] = car.publish(k * period, stamp, rng)
            rclpy.spin_once(car, timeout_sec=0.0)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            rclpy.spin_once(car, timeout_sec=0.05)
    finally:
        car.destroy_node()
        rclpy.shutdown()
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.wait(timeout=20)
    skip = round(1.0 * RATE)  # the first second: discovery and first-step effects
    stamps = sorted(sent)[skip:]
    medians = {}
    print(f"{'stack' if args.stack else 'five processes'}: {len(stamps)} IMU samples, load {os.getloadavg()[0]:.1f}")
    print(f"{'topic':24s} {'answered':>9s} {'<=5 ms':>7s} {'median ms':>10s} {'p95 ms':>8s}")
    for topic in CHAIN:
        lat = [(car.arrivals[topic.name][s] - sent[s]) * 1e-6 for s in stamps if s in car.arrivals[topic.name]]
        if not lat:
            print(f"{topic.name:24s} none")
            continue
        lat.sort()
        medians[topic.name] = statistics.median(lat)
        within = sum(x <= 5.0 for x in lat) / len(stamps)
        print(f"{topic.name:24s} {len(lat) / len(stamps):9.1%} {within:7.1%} {medians[topic.name]:10.2f} "
              f"{lat[int(0.95 * (len(lat) - 1))]:8.2f}")
    first_hop = min(medians.get(topics.LATERAL.name, 0), medians.get(topics.TRACTION.name, 0)) or None
    if first_hop and topics.VOLTAGE.name in medians:
        print(f"command median / first estimate median: {medians[topics.VOLTAGE.name] / first_hop:.2f}")


if __name__ == "__main__":
    main()

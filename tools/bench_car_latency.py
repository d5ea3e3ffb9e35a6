"""Where the latency of the car-facing stack goes, hop by hop (issue 14's "95 % within 5 ms" target).

Starts the five estimator and controller executables bare (as ``ros2 run`` does, the car's defaults), or the
composed ``edtsc_stack`` (``--stack``), and plays a car as tests/car/test_tried_as_a_car.py does: an IMU at 200 Hz
with the sensor-data QoS, stamped with the wall clock at its publish, the other sensors stamped independently
with +-2 ms of jitter. Prints per chain output (the two estimates, the two controls, the command) the share of
the IMU samples answered at all and within 5 ms, the median and 95th percentile of (arrival - IMU stamp) [ms],
and each stack process's CPU per 5 ms step over the measured window.

Three roles, three processes, so that none of them delays another's timing: the stack; the car (``--play``, this
file re-run as a child: it only publishes, paced by the monotonic clock); and this process, which only records,
on rclpy's EventsExecutor, the wall-clock arrival of every chain output. Latency is taken on one host's wall clock
(the IMU stamp is ``time.time_ns()`` at the IMU publish). A first version recorded in the car's own process,
whose one-callback-per-``spin_once`` loop between its publishes fell behind: it read a backlog of its own as the
stack's latency (68 ms command median on a quiet host, docs/measurements.md).

A measurement, not a test (wall clock; the figures go in docs/measurements.md):

    source env.sh && python tools/bench_car_latency.py [--stack] [--seconds 8]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from edtsc_bringup.api.bench import ChildCpuSampler
from edtsc_bringup.api.graph import executable_path
from edtsc_common import signals, topics
from edtsc_common.bench_reference import python_reference_ns_per_op
from edtsc_common.cdr import FastDeserializer, FastSerializer
from edtsc_common.node_specs import core_nodes
from edtsc_common.topics import message_class

RATE = 200.0  # [Hz] the IMU and the control rate
WARM_UP = 1.0  # [s] of the played car not counted: discovery and first-step effects
SETTLE = 2.0  # [s] between the stack's endpoints matching and the first IMU sample
JITTER_NS = 2_000_000  # [ns] the other sensors' stamps, independently, uniform in +-this
CHAIN = (topics.LATERAL, topics.TRACTION, topics.YAW, topics.SLIP, topics.VOLTAGE)
SENSORS = (topics.IMU, topics.WHEELS, topics.MOTOR_FEEDBACK, topics.DRIVER)


def car_sample(t: float) -> dict[str, object]:
    """The car's sensors at ``t`` [s]: 10 m/s straight, from 2 s a left turn at 0.32 rad/s."""
    w, gamma = 10.0 / 0.23, (0.32 if t > 2.0 else 0.0)
    return {topics.IMU.name: signals.ImuReading(gamma, 0.0, 10 * gamma),
            topics.WHEELS.name: signals.WheelSpeeds(w, w, w, w),
            topics.MOTOR_FEEDBACK.name: signals.MotorFeedback(5.0, 5.0, w / 0.25, w / 0.25),
            topics.DRIVER.name: signals.DriverInput(0.05 if t > 2.0 else 0.0, 0.05, 0.4 * w / 0.25)}


def play(seconds: float, readers: int, stamps_file: Path) -> None:
    """The car: publish ``seconds`` of sensors at RATE once the stack is up; write the IMU stamps [ns] as JSON."""
    rclpy.init()
    node = Node("car_player")
    reliable = QoSProfile(depth=10)
    pubs = {t.name: node.create_publisher(message_class(t.msgtype), t.name,
                                          qos_profile_sensor_data if t is topics.IMU else reliable) for t in SENSORS}
    pack = {t.name: FastSerializer(t).serialize for t in SENSORS}
    deadline = time.monotonic() + 120
    while node.count_subscribers(topics.IMU.name) < readers or node.count_publishers(topics.VOLTAGE.name) < 1:
        if time.monotonic() > deadline:
            raise SystemExit("car player: the stack did not come up in 120 s")
        time.sleep(0.05)
    time.sleep(SETTLE)
    rng, period, stamps = random.Random(7), 1.0 / RATE, []
    started = time.monotonic()
    for k in range(round(seconds * RATE)):
        while (wait := started + k * period - time.monotonic()) > 0:
            time.sleep(wait)
        sample, stamp = car_sample(k * period), time.time_ns()
        pubs[topics.IMU.name].publish(pack[topics.IMU.name](stamp, sample[topics.IMU.name]))
        for name in (topics.WHEELS.name, topics.MOTOR_FEEDBACK.name, topics.DRIVER.name):
            pubs[name].publish(pack[name](stamp + rng.randint(-JITTER_NS, JITTER_NS), sample[name]))
        stamps.append(stamp)
    time.sleep(0.5)  # the last answers
    stamps_file.write_text(json.dumps(stamps))
    node.destroy_node()
    rclpy.shutdown()


def _start_stack(stack: bool, logs: Path, fifo: int | None) -> list[tuple[str, subprocess.Popen]]:
    specs = [("edtsc_bringup", "edtsc_stack")] if stack else [(s.package, s.executable) for s in core_nodes()]
    prefix = ["chrt", "--fifo", str(fifo)] if fifo else []
    out = []
    for package, executable in specs:
        with open(logs / f"{executable}.log", "wb") as log:
            out.append((executable, subprocess.Popen([*prefix, str(executable_path(package, executable))], stdout=log,
                                                     stderr=subprocess.STDOUT)))
    return out


def record(seconds: float, stack: bool,
           fifo: int | None) -> tuple[dict[str, dict[int, int]], list[int], dict[str, float]]:
    """Run the stack and the car; (arrival wall ns by stamp per chain topic, IMU stamps, CPU s per stack
    process over the counted window)."""
    from rclpy.experimental import EventsExecutor

    logs = Path(tempfile.mkdtemp(prefix="car-latency-"))
    processes = _start_stack(stack, logs, fifo)
    rclpy.init()
    node, executor = Node("car_latency_recorder"), EventsExecutor()
    executor.add_node(node)
    arrivals: dict[str, dict[int, int]] = {t.name: {} for t in CHAIN}
    for topic in CHAIN:
        node.create_subscription(message_class(topic.msgtype), topic.name,
                                 _recorder(arrivals[topic.name], FastDeserializer(topic).deserialize),
                                 QoSProfile(depth=100), raw=True)
    stamps_file = logs / "imu_stamps.json"
    player = subprocess.Popen([sys.executable, __file__, "--play", "--seconds", str(seconds),
                               "--readers", "1" if stack else "2", "--stamps", str(stamps_file)])
    stack_names = {name for name, _ in processes}
    try:
        with ChildCpuSampler() as sampler:  # this process's children: the stack's processes and the car
            marked = False
            while player.poll() is None:
                executor.spin_once(timeout_sec=0.05)
                if not marked and arrivals[topics.VOLTAGE.name]:
                    time.sleep(WARM_UP)  # not spun: the readers' queues (depth 100) hold this second's answers
                    sampler.mark()
                    marked = True
        cpu = {name: s for name, s in sampler.cpu_seconds().items() if name in stack_names}
    finally:
        node.destroy_node()
        rclpy.shutdown()
        for _, proc in processes:
            proc.terminate()
        for _, proc in processes:
            proc.wait(timeout=20)
    if player.returncode != 0 or not stamps_file.exists():
        raise SystemExit(f"the car player failed; logs in {logs}")
    return arrivals, json.loads(stamps_file.read_text()), cpu


def _recorder(arrivals: dict[int, int], read):
    def on_message(raw: bytes) -> None:
        now = time.time_ns()
        stamp, _ = read(raw)
        arrivals.setdefault(stamp, now)
    return on_message


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stack", action="store_true", help="the composed edtsc_stack instead of five processes")
    parser.add_argument("--seconds", type=float, default=8.0, help="seconds of the car played (the first not counted)")
    parser.add_argument("--fifo", type=int, metavar="PRIORITY",
                        help="run the stack's processes SCHED_FIFO at this priority (chrt; root or CAP_SYS_NICE)")
    parser.add_argument("--play", action="store_true", help=argparse.SUPPRESS)  # the child: the car
    parser.add_argument("--readers", type=int, default=2, help=argparse.SUPPRESS)
    parser.add_argument("--stamps", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.play:
        play(args.seconds, args.readers, args.stamps)
        return
    os.environ.update(ROS_DOMAIN_ID=str(30 + os.getpid() % 30), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    reference = python_reference_ns_per_op()
    arrivals, imu_stamps, cpu = record(args.seconds, args.stack, args.fifo)
    counted = imu_stamps[round(WARM_UP * RATE):]
    steps = len(counted)
    print(f"{'edtsc_stack' if args.stack else 'five processes'}"
          f"{f' (SCHED_FIFO {args.fifo})' if args.fifo else ''}: {steps} IMU samples counted, "
          f"load {os.getloadavg()[0]:.1f}, python_reference_ns_per_op {reference:.0f}")
    print(f"{'topic':24s} {'answered':>9s} {'<=5 ms':>7s} {'median ms':>10s} {'p95 ms':>8s}")
    for topic in CHAIN:
        latency = sorted((arrivals[topic.name][s] - s) * 1e-6 for s in counted if s in arrivals[topic.name])
        if not latency:
            print(f"{topic.name:24s} none")
            continue
        within = sum(x <= 5.0 for x in latency) / steps
        print(f"{topic.name:24s} {len(latency) / steps:9.1%} {within:7.1%} {statistics.median(latency):10.2f} "
              f"{latency[int(0.95 * (len(latency) - 1))]:8.2f}")
    per_step = {name: seconds * 1e3 / steps for name, seconds in cpu.items()}
    print("CPU per 5 ms step [ms]: " + ", ".join(f"{name} {ms:.2f}" for name, ms in per_step.items())
          + f"; all {sum(per_step.values()):.2f}")


if __name__ == "__main__":
    main()

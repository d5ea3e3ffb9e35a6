"""The core nodes as managed (lifecycle) nodes: autostart, the transitions, and the integrator's neutral command."""

from __future__ import annotations

import dataclasses
import math

import pytest
import rclpy
from lifecycle_msgs.msg import State

from edtsc_common import signals as W
from edtsc_common.core_node import CoreNode
from edtsc_common.node_specs import by_name
from edtsc_common.topics import VOLTAGE

pytestmark = pytest.mark.ros
STEP_NS = 5_000_000


@pytest.fixture
def ros(isolated_ros_domain):
    def start(*parameters: str):
        args = ["--ros-args", "-p", "sync.policy:=exact"]
        for p in parameters:
            args += ["-p", p]
        rclpy.init(args=args)

    yield start
    rclpy.shutdown()


def _state(node: CoreNode) -> int:
    return node._state_machine.current_state[0]


def test_a_bare_start_configures_and_activates_itself(ros):
    ros()
    node = CoreNode(by_name("slip_controller"))
    assert _state(node) == State.PRIMARY_STATE_ACTIVE
    assert node.core is not None and node.open_outputs == ("/control/slip",)
    node.destroy_node()


def test_without_autostart_nothing_runs_until_the_manager_says_so(ros):
    ros("autostart:=false")
    node = CoreNode(by_name("slip_controller"))
    assert _state(node) == State.PRIMARY_STATE_UNCONFIGURED and node.core is None and node.open_outputs == ()
    node.trigger_configure()
    assert _state(node) == State.PRIMARY_STATE_INACTIVE and node.core is not None
    node.trigger_activate()
    assert _state(node) == State.PRIMARY_STATE_ACTIVE and node.open_outputs == ("/control/slip",)
    node.trigger_deactivate()
    assert node.open_outputs == () and _state(node) == State.PRIMARY_STATE_INACTIVE
    node.trigger_cleanup()
    assert node.core is None and _state(node) == State.PRIMARY_STATE_UNCONFIGURED
    node.destroy_node()


def test_a_deactivating_integrator_publishes_zero_torque_first(ros):
    ros("run.mode:=fis")
    node = CoreNode(by_name("integrator"))
    sent = []
    original = node.publish_output
    node.publish_output = lambda topic, stamp, value: (sent.append((topic, stamp, value)), original(topic, stamp,
                                                                                                     value))
    traction = W.TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 27.8)  # 100 km/h
    feedback = W.MotorFeedback(0.0, 0.0, 486.0, math.nan)  # the right shaft's speed lost
    for name, value in (("driver", W.WARM_UP_DRIVER), ("yaw", W.WARM_UP_YAW), ("slip", W.WARM_UP_SLIP),
                        ("traction", traction), ("feedback", feedback), ("wheels", W.WARM_UP_WHEELS)):
        node.receive(name, 3 * STEP_NS, value)
    node.trigger_deactivate()
    assert len(sent) == 1 and sent[0][:2] == (VOLTAGE.name, 3 * STEP_NS)
    command = sent[0][2]
    # zero current, V = K_b omega_m: at the measured shaft speed (left, 194.4 V), else at the no-slip one,
    # K_b v / (r G) = 0.4 x 27.8 / (0.23 x 0.25) = 193.4 V (right); not 0 V, which would brake with -I_max
    assert command.left == pytest.approx(0.4 * 486.0)
    assert command.right == pytest.approx(0.4 * 27.8 / (0.23 * 0.25))
    node.destroy_node()


INTEGRATOR_INPUTS = (("driver", W.WARM_UP_DRIVER), ("yaw", W.WARM_UP_YAW), ("slip", W.WARM_UP_SLIP),
                     ("traction", W.WARM_UP_TRACTION), ("feedback", W.WARM_UP_FEEDBACK), ("wheels", W.WARM_UP_WHEELS))


def test_a_starved_input_is_reported_on_the_watchdog_timer_naming_it_and_recovery_once(ros):
    # lockstep (sync.policy exact): the node's clock is the newest stamp received; watchdog.input_timeout 7.5 ms
    ros("run.mode:=fis")
    node = CoreNode(by_name("integrator"))
    reported = []
    node.publish_extra_status = lambda name, level, message, values: reported.append((name, level, message, values))
    for k in range(3):
        for name, value in INTEGRATOR_INPUTS:
            node.receive(name, k * STEP_NS, value)
    node.report_health()
    assert reported == []  # a healthy node publishes nothing extra (fault-free bags unchanged)
    for k in range(3, 5):  # /control/yaw stops after stamp 2: at stamp 4 its age is 10 ms
        for name, value in INTEGRATOR_INPUTS:
            if name != "yaw":
                node.receive(name, k * STEP_NS, value)
    node.report_health()
    node.report_health()  # repeated while it lasts
    assert [r[:3] for r in reported] == [("integrator/inputs", 2, "stale or non-finite input: yaw")] * 2
    assert reported[0][3] == {"stale_inputs": "yaw", "fallback_level": "0"}
    for name, value in INTEGRATOR_INPUTS:
        node.receive(name, 5 * STEP_NS, value)
    node.report_health()
    node.report_health()
    assert [r[1] for r in reported] == [2, 2, 0]  # OK once when it is over, then silent
    node.destroy_node()


def test_a_non_finite_input_is_reported_at_once(ros):
    ros()
    node = CoreNode(by_name("slip_controller"))
    node.receive("driver", 0, W.WARM_UP_DRIVER)
    node.receive("traction", 0, W.TractionEstimate(0.0, 0.0, 0.0, 0.0, float("nan"), 0.0, 20.0))
    assert node.input_health()[:2] == (2, "stale or non-finite input: traction")
    node.destroy_node()


def _client_call(node, future_of):
    """Spin the node (server and client live in one process here) until the client's future completes."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    future = future_of()
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    executor.remove_node(node)
    assert future.done(), "no answer from the parameter service"
    return future.result()


def test_a_valid_change_through_the_parameter_client_takes_effect_on_the_next_step(ros):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    ros()
    node = CoreNode(by_name("slip_controller"))
    client = AsyncParameterClient(node, "slip_controller")
    assert client.wait_for_services(timeout_sec=10.0)
    result = _client_call(node, lambda: client.set_parameters(
        [Parameter("slip_controller.proportional_gain", value=30.0)]))
    assert result.results[0].successful
    assert node.core.params.slip_controller.proportional_gain == 20.0  # not in the middle of anything
    node.receive("traction", 0, W.WARM_UP_TRACTION)
    node.receive("driver", 0, W.WARM_UP_DRIVER)
    assert node.core.params.slip_controller.proportional_gain == 30.0  # applied before that step
    node.destroy_node()


def test_a_gain_change_keeps_the_yaw_pis_integral_which_goes_on_with_the_new_gain(ros):
    """Issue 14: ``ros2 param set`` applies to the running core (edtsc_common.retune), not a new one: the yaw
    PI's integral S of a constant error goes on across the change, and N_z uses the new K_i from the next step."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    ros()
    node = CoreNode(by_name("yaw_controller"))
    omega = 20.0 / 0.23
    error = 0.01  # [rad/s] straight at 20 m/s: gamma_des = 0

    def step(k: int) -> None:
        node.receive("imu", k * STEP_NS, W.ImuReading(yaw_rate=error, ax=0.0, ay=0.0))
        node.receive("driver", k * STEP_NS, W.DriverInput(0.0, 0.3, 100.0))
        node.receive("wheels", k * STEP_NS, W.WheelSpeeds(omega, omega, omega, omega))
        # the observer's yaw rate agrees with the gyro (the default yaw_rate_source blends the two)
        node.receive("lateral", k * STEP_NS, dataclasses.replace(W.WARM_UP_LATERAL, yaw_rate=error))
        node.receive("traction", k * STEP_NS, W.TractionEstimate(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 20.0))

    for k in range(20):
        step(k)
    core = node.core
    assert core.integral == pytest.approx(error * 0.005 * 20)
    client = AsyncParameterClient(node, "yaw_controller")
    assert client.wait_for_services(timeout_sec=10.0)
    old_ki = core.params.yaw_controller.integral_gain
    result = _client_call(node, lambda: client.set_parameters(
        [Parameter("yaw_controller.integral_gain", value=2.0 * old_ki)]))
    assert result.results[0].successful
    step(20)
    assert node.core is core  # the same core, not a rebuilt one
    assert core.integral == pytest.approx(error * 0.005 * 21)  # S went on (a rebuilt core would hold e dt)
    assert core.params.yaw_controller.integral_gain == 2.0 * old_ki and core._ki == 2.0 * old_ki
    node.destroy_node()


@pytest.mark.parametrize("name, value, reason", [
    ("slip_controller.proportional_gain", -1.0, "slip_controller.proportional_gain"),
    ("slip_controller.slip_ratio_reference", 2.0, "slip_controller.slip_ratio_reference"),
    ("vehicle.mass", 300.0, "vehicle.mass"),  # geometry is read only
])
def test_an_invalid_change_is_refused_with_the_key_named(ros, name, value, reason):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    ros()
    node = CoreNode(by_name("slip_controller"))
    client = AsyncParameterClient(node, "slip_controller")
    assert client.wait_for_services(timeout_sec=10.0)
    result = _client_call(node, lambda: client.set_parameters([Parameter(name, value=value)]))
    assert not result.results[0].successful and reason in result.results[0].reason
    assert node.core.params.slip_controller.proportional_gain == 20.0
    node.destroy_node()


def test_the_integrator_passes_the_differential_command_until_engaged(ros):
    from std_srvs.srv import SetBool

    ros("run.mode:=fis")
    node = CoreNode(by_name("integrator"))
    assert not node.engaged and node.core.mode == "off"  # a car's default: command.engaged false
    client = node.create_client(SetBool, "/integrator/engage")
    assert client.wait_for_service(timeout_sec=10.0)
    answer = _client_call(node, lambda: client.call_async(SetBool.Request(data=True)))
    assert answer.success and node.engaged and node.core.mode == "fis"
    answer = _client_call(node, lambda: client.call_async(SetBool.Request(data=False)))
    assert node.core.mode == "off"
    node.destroy_node()


def test_the_sil_launcher_starts_the_integrator_engaged(ros):
    ros("run.mode:=fis", "command.engaged:=true")
    node = CoreNode(by_name("integrator"))
    assert node.engaged and node.core.mode == "fis"
    node.destroy_node()


def test_in_realtime_the_integrator_publishes_every_period_when_its_trigger_stops(ros):
    # sync.policy latest (realtime, a car): steps start on /control/yaw; the node's clock is sim time from /clock
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from edtsc_control.fallback import FallbackLevel

    ros("run.mode:=fis", "sync.policy:=latest", "qos.profile:=car", "use_sim_time:=true")
    node = CoreNode(by_name("integrator"))
    clock_node = rclpy.create_node("test_clock")
    clock = clock_node.create_publisher(Clock, "/clock", 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    executor.add_node(clock_node)
    computed = []
    original = node.compute
    node.compute = lambda inputs, dt=None: (computed.append(sorted(inputs)), original(inputs, dt))[1]

    def advance_to(stamp: int) -> None:
        message = Clock()
        message.clock.sec, message.clock.nanosec = divmod(stamp, 1_000_000_000)
        clock.publish(message)
        for _ in range(20):  # deliver the clock, then let any due timer run
            executor.spin_once(timeout_sec=0.01)
            if node.get_clock().now().nanoseconds >= stamp:
                break
        executor.spin_once(timeout_sec=0.01)

    stamp = 1_000_000_000
    for _ in range(4):  # healthy: every input each period, the trigger (yaw) last
        stamp += STEP_NS
        advance_to(stamp)
        for name, value in INTEGRATOR_INPUTS:
            node.receive(name, stamp, value)
    synchronised = len(computed)
    assert synchronised >= 3 and node.core.fallback.level is FallbackLevel.NORMAL
    for _ in range(8):  # /control/yaw stops: no synchronised step; the period timer steps on what arrives
        stamp += STEP_NS
        advance_to(stamp)
        for name, value in INTEGRATOR_INPUTS:
            if name != "yaw":
                node.receive(name, stamp, value)
    assert len(computed) - synchronised >= 4  # it kept publishing (one step per period once 1.5 periods passed)
    assert "yaw" not in computed[-1]
    assert node.core.fallback.level is FallbackLevel.DIFFERENTIAL and node.core.fallback.causes == ("yaw",)
    executor.shutdown()
    clock_node.destroy_node()
    node.destroy_node()

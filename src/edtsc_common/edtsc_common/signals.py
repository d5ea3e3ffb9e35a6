"""Domain values exchanged between the cores, one dataclass per message of the edtsc_msgs contract.

Field names and units are exactly those of the messages (src/edtsc_msgs/msg/*.msg), minus the header:
the ROS shells convert field by field, and the in-process engine passes these objects directly, so both
paths hand the cores the same float64 numbers. SI units, REP 103 signs (x forward, y left, z up, yaw
counter-clockwise positive). Per-wheel tuples are ordered FL, FR, RL, RR; per-motor tuples RL, RR.
"""

from __future__ import annotations

from dataclasses import dataclass

# Not frozen, on purpose: a frozen dataclass's __init__ sets every field through object.__setattr__, which made
# construction 2.7x slower (docs/measurements.md), and a 5 ms step builds about twenty
# of these (the GroundTruth alone has 26 fields). The cores treat every input as read-only (they build new
# values, never assign to a received one); tests/bringup/test_cores.py checks that no core changes its inputs.


@dataclass(slots=True)
class DriverInput:
    steering_angle: float  # [rad] front road-wheel angle, + = left
    throttle: float  # [-] 0..1
    voltage_demand: float  # [V] driver's V_cmd before the differential action


@dataclass(slots=True)
class ImuReading:
    yaw_rate: float  # [rad/s] angular_velocity.z
    ax: float  # [m/s^2] linear_acceleration.x, body frame
    ay: float  # [m/s^2] linear_acceleration.y, body frame


@dataclass(slots=True)
class WheelSpeeds:
    front_left: float  # [rad/s] + = rolling forward
    front_right: float
    rear_left: float
    rear_right: float


@dataclass(slots=True)
class MotorFeedback:
    current_left: float  # [A]
    current_right: float  # [A]
    speed_left: float  # [rad/s] motor shaft
    speed_right: float  # [rad/s] motor shaft
    current_limited_left: bool = False  # the inverter's status bit: its current limit binds
    current_limited_right: bool = False


@dataclass(slots=True)
class MotorVoltage:
    left: float  # [V]
    right: float  # [V]
    run_token: int = 0  # [-] the publishing integrator's run token (edtsc_common.command_token); 0: none


@dataclass(slots=True)
class MotorCurrent:
    """Current (torque) set-points of the rear motors (command.interface current; edtsc_msgs/MotorCurrent)."""

    left: float  # [A] phase current set-point I*, + = drive forward
    right: float  # [A]
    limits: int = 0  # [-] bit set: 1 left / 2 right clamped to +-motor.max_current, 4 non-finite input (0 A sent)
    run_token: int = 0  # [-] the run's command token (edtsc_common.command_token), as MotorVoltage's


@dataclass(slots=True)
class TractionEstimate:
    reaction_torque_left: float  # [N m] T_R at the motor shaft
    reaction_torque_right: float
    drive_force_left: float  # [N]
    drive_force_right: float
    slip_ratio_left: float  # [-]
    slip_ratio_right: float
    vehicle_speed: float  # [m/s]
    valid: bool = True


@dataclass(slots=True)
class LateralEstimate:
    body_slip_angle: float  # [rad]
    yaw_rate: float  # [rad/s]
    cornering_stiffness_front: float  # [N/rad] per tyre
    cornering_stiffness_rear: float  # [N/rad] per tyre
    cornering_stiffness_front_variance: float  # [(N/rad)^2]
    cornering_stiffness_rear_variance: float
    rls_updated: bool = False
    valid: bool = True
    # beyond the paper: the road-friction EKF of the lateral estimator (edtsc_estimators/friction.py); after the
    # two flags so that positional construction of the paper's fields stays as it was
    road_friction: float = 1.0  # [-] mu, 1 = the dry road the tyre data describe
    road_friction_variance: float = 0.09  # [-] P_mu
    yaw_rate_offset: float = 0.0  # [rad/s] the learnt gyro offset b_gamma (lateral/offsets.py), beyond the paper


@dataclass(slots=True)
class YawControl:
    yaw_rate_reference: float  # [rad/s]
    yaw_rate_error: float  # [rad/s] gamma - gamma_des (eq. 45)
    yaw_moment: float  # [N m] N_z


@dataclass(slots=True)
class SlipControl:
    slip_ratio_reference: float  # [-]
    voltage_correction_left: float  # [V]
    voltage_correction_right: float  # [V]


@dataclass(slots=True)
class FisOutput:
    correction_left: float  # [-] normalised V_corr,l
    correction_right: float
    input_yaw_rate_error: float  # [-] normalised
    input_slip_ratio_left: float  # [-] normalised
    input_slip_ratio_right: float
    gate_limits: int = 0  # [-] bit set of FisOutput.GATE_* (edtsc_control.command_gate.GateFlags.bits)
    fallback_level: int = 0  # [-] FisOutput.LEVEL_* (edtsc_control.fallback.FallbackLevel) of the step


@dataclass(slots=True)
class GroundTruth:
    """The plant's true state (topic /sim/ground_truth, message VehicleState)."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    yaw_rate: float
    ax: float
    ay: float
    body_slip_angle: float
    steering_angle: float
    distance: float
    path_lateral_error: float
    wheel_speed: tuple[float, float, float, float]
    slip_ratio: tuple[float, float, float, float]
    slip_angle: tuple[float, float, float, float]
    fx: tuple[float, float, float, float]
    fy: tuple[float, float, float, float]
    fz: tuple[float, float, float, float]
    mu: tuple[float, float, float, float]
    motor_current: tuple[float, float]
    motor_speed: tuple[float, float]
    motor_reaction_torque: tuple[float, float]
    drive_force: tuple[float, float]
    cornering_stiffness_front: float
    cornering_stiffness_rear: float
    yaw_rate_reference: float
    motor_current_limited: tuple[bool, bool] = (False, False)  # the inverter's current limit binds, RL, RR


@dataclass(slots=True)
class StepTiming:
    """Plant-side timing of one control step (topic /sim/step_timing)."""

    step: int  # [-] control step index k
    command_age: float  # [s] wall-clock age of the applied command at the plant (0 in the in-process engine)
    deadline_missed: bool  # no fresh command within the step's deadline
    command_step: int  # [-] step index of the applied command


# Neutral values of each input (a car rolling straight at 10 m/s with no drive): the nodes run their cores once on
# these at start-up, on a throw-away instance, so that lazy imports and numba's cache load (0.3 s for the FIS)
# happen before the first real step instead of stalling it; in realtime mode such a stall dropped whole seconds.
WARM_UP_IMU = ImuReading(yaw_rate=0.0, ax=0.0, ay=0.0)
WARM_UP_WHEELS = WheelSpeeds(front_left=43.5, front_right=43.5, rear_left=43.5, rear_right=43.5)
WARM_UP_FEEDBACK = MotorFeedback(current_left=0.0, current_right=0.0, speed_left=174.0, speed_right=174.0)
WARM_UP_DRIVER = DriverInput(steering_angle=0.0, throttle=0.0, voltage_demand=69.6)
WARM_UP_TRACTION = TractionEstimate(reaction_torque_left=0.0, reaction_torque_right=0.0, drive_force_left=0.0,
                                    drive_force_right=0.0, slip_ratio_left=0.0, slip_ratio_right=0.0,
                                    vehicle_speed=10.0)
WARM_UP_LATERAL = LateralEstimate(body_slip_angle=0.0, yaw_rate=0.0, cornering_stiffness_front=20000.0,
                                  cornering_stiffness_rear=20000.0, cornering_stiffness_front_variance=1.0,
                                  cornering_stiffness_rear_variance=1.0)
WARM_UP_YAW = YawControl(yaw_rate_reference=0.0, yaw_rate_error=0.0, yaw_moment=0.0)
WARM_UP_SLIP = SlipControl(slip_ratio_reference=0.1, voltage_correction_left=0.0, voltage_correction_right=0.0)

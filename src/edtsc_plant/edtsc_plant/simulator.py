"""The plant of one run: vehicle dynamics (model.py) stepped by RK4 (integrator.py), with the scenario's road,
driver and sensors (the scenario engineer's road.py, driver.py, sensors.py, scenarios.py). No rclpy.

Per control step k (t_k = k dt, dt = sim.control_period = 5 ms), in the order of docs/ARCHITECTURE.md:

1. At t_k the physical quantities of the state x_k are evaluated with the inputs that produced it (steering,
   friction and voltages of the interval [t_k-1, t_k)): tyre forces and loads, slips, accelerations. These are
   what an instrument sees at t_k, so the IMU's a_x, a_y and the ground truth's agree.
2. The sensor model measures them (one seeded draw per step): :meth:`sensors`.
3. The driver looks at the true state and the MEASURED motor speeds and decides delta_k and its voltage
   demand: :meth:`driver_input`. Its path projection gives the ground truth's distance and lateral error.
4. The road gives mu_k under each wheel from the CG's path coordinates and t_k.
5. The ground truth (:meth:`ground_truth`) reports those, plus the true linearised cornering stiffnesses at the
   current loads with mu_k and the reference yaw rate of eq. 24 with delta_k; its steering_angle is delta_k, the
   road-wheel angle applied from t_k.
6. :meth:`step` applies the command over [t_k, t_k+1) with delta_k and mu_k held (ZOH). A non-finite voltage
   is replaced by that motor's zero-torque voltage K_b omega_m (:meth:`zero_torque_command`: what an inverter
   does with a set-point it cannot use, no current; 0 V at speed would brake with the full current limit) and
   counted in ``rejected_commands``. With ``plant.ideal_yaw_moment`` (the design study's
   ideal actuator, docs/CONTROL_DESIGN.md) it also takes the yaw controller's N_z of step k and applies it to
   the body's yaw equation over the same interval (model.py, input YAW_MOMENT); a non-finite N_z is 0 and
   counted the same way.

The same seed gives bit-identical sensors, driver inputs and ground truth: the only randomness is the sensor
model's ``numpy.random.default_rng(seed)``, and the numba kernels are deterministic.
"""

from __future__ import annotations

import math

import numpy as np

from edtsc_common.errors import ParameterError
from edtsc_common.run import CONTROL_PERIOD
from edtsc_common.signals import (
    DriverInput,
    GroundTruth,
    ImuReading,
    MotorCurrent,
    MotorFeedback,
    MotorVoltage,
    WheelSpeeds,
)
from edtsc_plant import model as m
from edtsc_plant.current_loop import deadbeat_voltage
from edtsc_plant.driver import Driver
from edtsc_plant.integrator import rk4_advance
from edtsc_plant.params import PlantParams
from edtsc_plant.scenarios import Scenario, build_scenario
from edtsc_plant.sensors import SensorModel, SensorReadings


class PlantDivergedError(RuntimeError):
    """The integrated state became non-finite: a model or parameter defect, never a user input (inputs are
    sanitised before they reach the kernels)."""


class PlantSimulator:
    """The SIL plant. ``PlantSimulator(params, seed=1)``; then per step sensors(), driver_input(),
    ground_truth(), step(command)."""

    def __init__(self, params: PlantParams, *, seed: int) -> None:
        self.params = params
        vehicle = params.vehicle
        self._p = m.pack_parameters(params)
        self._period = float(params.sim.control_period)
        if abs(self._period - CONTROL_PERIOD) > 1e-12:
            raise ParameterError(f"sim.control_period: the SIL plant steps every node's {CONTROL_PERIOD} s control "
                                 f"period, got {self._period!r}")
        self._substeps = int(params.sim.substeps)
        self.ideal_yaw_moment = bool(params.plant.ideal_yaw_moment)
        self.scenario: Scenario = build_scenario(
            params.scenario, road=params.road, cg_to_front_axle=vehicle.cg_to_front_axle,
            cg_to_rear_axle=vehicle.cg_to_rear_axle, track_width=vehicle.track_width)
        scenario = self.scenario
        x0, y0, yaw0 = scenario.initial_pose
        self._x = m.initial_state(speed=scenario.initial_speed, x=x0, y=y0, yaw=yaw0,
                                  wheel_radius=vehicle.wheel_radius)
        self._sensor_model = SensorModel(params.sensors, seed=seed)
        self._driver = Driver(
            params.driver, path=scenario.path, speed_profile=scenario.speed_profile,
            throttle_policy=scenario.throttle, steering_override=scenario.steering_override,
            wheelbase=vehicle.wheelbase, back_emf_constant=params.motor.back_emf_mechanical,
            motor_resistance=params.motor.resistance, supply_voltage=params.motor.supply_voltage,
            dt=self._period)
        self._road = scenario.road
        self._max_steps = max(1, round(scenario.duration / self._period))
        self._step = 0
        self.rejected_commands = 0
        # u_applied: the inputs of the interval that ended at the current state; u_next: those of the next one
        self._u_applied = np.zeros(m.N_INPUTS)
        self._u_next = np.zeros(m.N_INPUTS)
        mu0 = self._road.mu_at(s=0.0, lateral_error=0.0, heading_error=0.0, t=0.0)
        self._u_applied[m.U_MU:m.U_MU + 4] = mu0
        self._u_next[m.U_MU:m.U_MU + 4] = mu0
        # no command has acted yet: x_0 is reported as if the inverters held zero torque (no current-limit flag)
        neutral = self.zero_torque_command()
        self._u_applied[m.U_VOLTAGE:m.U_VOLTAGE + 2] = (neutral.left, neutral.right)
        self._out = np.zeros(m.N_OUTPUTS)
        self._previous = np.empty(m.N_STATES)
        self._readings: SensorReadings
        self._driver_input: DriverInput
        self._truth: GroundTruth | None = None
        self._prepare()

    # --- properties --------------------------------------------------------------------------------
    @property
    def dt(self) -> float:
        """Control period [s] (0.005)."""
        return self._period

    @property
    def step_index(self) -> int:
        """k, the index of the step whose outputs are current."""
        return self._step

    @property
    def time(self) -> float:
        """t_k = k dt [s]."""
        return self._step * self._period

    @property
    def finished(self) -> bool:
        """True once the scenario's duration has elapsed or the car has passed the path's end distance."""
        return self._step >= self._max_steps or self._driver.progress >= self.scenario.end_distance

    @property
    def state(self) -> np.ndarray:
        """A copy of the plant state vector (layout: model.py)."""
        return self._x.copy()

    # --- per step ----------------------------------------------------------------------------------
    def sensors(self) -> tuple[ImuReading, WheelSpeeds, MotorFeedback]:
        """This step's noisy measurements (IMU, wheel speeds, motor feedback)."""
        r = self._readings
        return r.imu, r.wheels, r.motors

    def driver_input(self) -> DriverInput:
        """This step's driver command (the driver saw the true state and the measured motor speeds)."""
        return self._driver_input

    def ground_truth(self) -> GroundTruth:
        """This step's true state (message VehicleState)."""
        if self._truth is None:
            self._truth = self._build_truth()
        return self._truth

    def step(self, command: MotorVoltage | MotorCurrent, yaw_moment: float | None = None) -> None:
        """Apply ``command`` over [t_k, t_k+1) (zero-order hold, RK4 substeps of the twin-track model) and
        prepare step k+1's sensors, driver input and ground truth.

        Parameters
        ----------
        command : MotorVoltage or MotorCurrent
            ``left`` (RL motor) and ``right`` (RR motor) terminal voltages [V]. A non-finite value is applied
            as that motor's zero-torque voltage (:meth:`zero_torque_command`) and counted in
            :attr:`rejected_commands` (non-finite values never reach a motor). A MotorCurrent
            (``command.interface: current``) holds current set-points [A] instead, which the inverter's current
            loop turns into this step's voltages (:meth:`inverter_voltages`; a non-finite one is 0 A, counted).
        yaw_moment : float or None
            N_z [N m] about +z: required with ``plant.ideal_yaw_moment`` and refused without it (the ideal
            actuator's moment, applied straight to the body over the same interval).

        Returns
        -------
        None
            The state advances in place; read it with :meth:`sensors`, :meth:`driver_input` and
            :meth:`ground_truth`.

        Raises
        ------
        PlantDivergedError
            If the integrated state becomes non-finite (the state of step k is kept).
        """
        if isinstance(command, MotorCurrent):
            command = self.inverter_voltages(command)
        left = command.left
        right = command.right
        if not (math.isfinite(left) and math.isfinite(right)):
            self.rejected_commands += 1
            neutral = self.zero_torque_command()
            left = left if math.isfinite(left) else neutral.left
            right = right if math.isfinite(right) else neutral.right
        u = self._u_next
        u[m.U_VOLTAGE] = left
        u[m.U_VOLTAGE + 1] = right
        if self.ideal_yaw_moment:
            if yaw_moment is None:
                raise ValueError("plant.ideal_yaw_moment is on: step() needs the yaw controller's yaw_moment")
            if not math.isfinite(yaw_moment):
                self.rejected_commands += 1
                yaw_moment = 0.0
            u[m.U_YAW_MOMENT] = yaw_moment
        elif yaw_moment is not None:
            raise ValueError("step(yaw_moment=...) needs plant.ideal_yaw_moment: true")
        np.copyto(self._previous, self._x)
        if not rk4_advance(self._x, u, self._p, self._period, self._substeps):
            np.copyto(self._x, self._previous)
            raise PlantDivergedError(f"plant state became non-finite in step {self._step} "
                                     f"(t = {self.time:.3f} s, command {left:g} V / {right:g} V)")
        self._u_applied, self._u_next = u, self._u_applied
        self._u_next[:] = u
        self._step += 1
        self._prepare()

    def inverter_voltages(self, command: MotorCurrent) -> MotorVoltage:
        """The voltages [V] of this step by which the torque-controlled inverters track the current set-points
        (edtsc_plant/current_loop.py, on the true phase currents and shaft speeds; a non-finite set-point is 0 A,
        counted in :attr:`rejected_commands`)."""
        motor = self.params.motor
        x = self._x
        if not (math.isfinite(command.left) and math.isfinite(command.right)):
            self.rejected_commands += 1
        volts = [deadbeat_voltage(setpoint, float(x[m.CURRENT + j]), float(x[m.OMEGA + 2 + j]) / motor.gear_ratio,
                                  back_emf_constant=motor.back_emf_mechanical, resistance=motor.resistance,
                                  inductance=motor.inductance, period=self._period, max_current=motor.max_current)
                 for j, setpoint in enumerate((command.left, command.right))]
        return MotorVoltage(left=volts[0], right=volts[1])

    def zero_torque_command(self) -> MotorVoltage:
        """The motors' zero-torque voltages K_b omega_m [V] at the current true shaft speeds (RL, RR).

        By eq. 2 at steady state, I = (V - K_b omega_m) / R: the back-EMF, not 0 V, is the command that drives no
        current (0 V at 100 km/h asks -27,600 A, which the inverter limits to -motor.max_current: a braking
        wheel). The plant uses it where an inverter has no usable set-point.
        """
        k_b = self.params.motor.back_emf_mechanical
        gear = self.params.motor.gear_ratio
        x = self._x
        return MotorVoltage(left=k_b * float(x[m.OMEGA + 2]) / gear, right=k_b * float(x[m.OMEGA + 3]) / gear)

    # --- internals ---------------------------------------------------------------------------------
    def _prepare(self) -> None:
        """Outputs of the current state, its measurement, the driver's decision and the road under the wheels."""
        x = self._x
        out = self._out
        m.outputs_into(x, self._u_applied, self._p, out)
        xs = x.tolist()
        outs = out.tolist()
        readings = self._sensor_model.measure(
            yaw_rate=xs[m.YAW_RATE], ax=outs[m.O_AX], ay=outs[m.O_AY], wheel_speed=xs[m.OMEGA:m.OMEGA + 4],
            motor_current=xs[m.CURRENT:m.CURRENT + 2], motor_speed=outs[m.O_MOTOR_SPEED:m.O_MOTOR_SPEED + 2],
            steering_angle=float(self._u_applied[m.U_STEER]),
            current_limited=(outs[m.O_CURRENT_LIMITED] != 0.0, outs[m.O_CURRENT_LIMITED + 1] != 0.0))
        t = self.time
        driver = self._driver
        command = driver.step(t=t, x=xs[m.X], y=xs[m.Y], yaw=xs[m.YAW], vx=xs[m.VX], vy=xs[m.VY],
                              yaw_rate=xs[m.YAW_RATE], motor_speed_left=readings.motors.speed_left,
                              motor_speed_right=readings.motors.speed_right)
        u = self._u_next
        if math.isfinite(command.steering_angle):  # else hold the last road-wheel angle
            u[m.U_STEER] = command.steering_angle
        mu = self._road.mu_at(s=driver.progress, lateral_error=driver.lateral_error,
                              heading_error=driver.heading_error, t=t)
        for i in range(4):
            if math.isfinite(mu[i]) and mu[i] > 0.0:  # else hold the last good friction
                u[m.U_MU + i] = mu[i]
        m.reference_into(x, u, self._p, out)
        self._readings = readings
        self._driver_input = command
        self._truth = None

    def _build_truth(self) -> GroundTruth:
        xs = self._x.tolist()
        o = self._out.tolist()
        u = self._u_next
        driver = self._driver
        return GroundTruth(
            x=xs[m.X], y=xs[m.Y], yaw=math.remainder(xs[m.YAW], math.tau), vx=xs[m.VX], vy=xs[m.VY],
            yaw_rate=xs[m.YAW_RATE], ax=o[m.O_AX], ay=o[m.O_AY], body_slip_angle=o[m.O_BODY_SLIP],
            steering_angle=float(u[m.U_STEER]), distance=driver.progress,
            path_lateral_error=driver.lateral_error,
            wheel_speed=tuple(xs[m.OMEGA:m.OMEGA + 4]),
            slip_ratio=tuple(o[m.O_SLIP_RATIO:m.O_SLIP_RATIO + 4]),
            slip_angle=tuple(o[m.O_SLIP_ANGLE:m.O_SLIP_ANGLE + 4]),
            fx=tuple(o[m.O_FX:m.O_FX + 4]), fy=tuple(o[m.O_FY:m.O_FY + 4]), fz=tuple(o[m.O_FZ:m.O_FZ + 4]),
            mu=tuple(u[m.U_MU:m.U_MU + 4].tolist()),
            motor_current=tuple(xs[m.CURRENT:m.CURRENT + 2]),
            motor_speed=tuple(o[m.O_MOTOR_SPEED:m.O_MOTOR_SPEED + 2]),
            motor_reaction_torque=tuple(o[m.O_REACTION_TORQUE:m.O_REACTION_TORQUE + 2]),
            drive_force=tuple(o[m.O_DRIVE_FORCE:m.O_DRIVE_FORCE + 2]),
            cornering_stiffness_front=o[m.O_STIFFNESS_FRONT], cornering_stiffness_rear=o[m.O_STIFFNESS_REAR],
            yaw_rate_reference=o[m.O_YAW_RATE_REFERENCE],
            motor_current_limited=(o[m.O_CURRENT_LIMITED] != 0.0, o[m.O_CURRENT_LIMITED + 1] != 0.0),
        )

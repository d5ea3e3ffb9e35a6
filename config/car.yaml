# The car interface (issue 14): how the estimator and control nodes meet a real car's drivers. The SIL plant is
# the car of these defaults: IMU at the CG with the body's axes, volts to the inverters, lossless lockstep QoS
# chosen by the launcher. src/edtsc_common/edtsc_common/car/.
car:
  imu_topic: {value: /car/imu, unit: "-", source: "sensor_msgs/Imu of the car's IMU driver, in its own frame: the car_adapter node moves it to the CG and publishes /imu/data"}
  joint_state_topic: {value: /joint_states, unit: "-", source: "sensor_msgs/JointState of the car's ros2_control joint_state_broadcaster (its default topic): car_adapter publishes /wheels/speed and /motors/feedback from it"}
  imu_roll: {value: 0.0, unit: rad, source: "Rotation imu_link -> base_link about x (URDF rpy). 0: the SIL's IMU has the body's axes; a car takes it from its URDF's IMU joint"}
  imu_pitch: {value: 0.0, unit: rad, source: "Rotation imu_link -> base_link about y (URDF rpy); see imu_roll"}
  imu_yaw: {value: 0.0, unit: rad, source: "Rotation imu_link -> base_link about z (URDF rpy); see imu_roll"}
  imu_lever_arm: {value: [0.0, 0.0, 0.0], unit: m, source: "Position of the IMU from the CG in base_link (x, y, z). 0: the SIL's IMU is at the CG; a car measures it (the CG from corner weights and a tilt test)"}
  imu_angular_acceleration_time_constant: {value: 0.02, unit: s, source: "Chosen: first-order filter on the differentiated body rate for the lever arm's tangential term (imu_mounting.py): a raw 5 ms difference of the gyro's 3e-3 rad/s noise is 0.6 rad/s^2; 20 ms (four periods) cuts it to ~0.1 rad/s^2 at a 22.5 ms lag"}
  wheel_joints: {value: [wheel_front_left_joint, wheel_front_right_joint, wheel_rear_left_joint, wheel_rear_right_joint], unit: "-", source: "JointState names of the wheels FL, FR, RL, RR (joint_state.py); the names a ros2_control joint_state_broadcaster reports for a car's URDF, set per car"}
  motor_joints: {value: [motor_rear_left_joint, motor_rear_right_joint], unit: "-", source: "JointState names of the rear motors RL, RR; set per car"}
  motor_velocity_at: {value: motor, unit: "-", source: "motor | wheel: whether the motor joints' velocity is the shaft's or the wheel's (then divided by motor.gear_ratio, eq. 3)"}
  motor_effort: {value: current, unit: "-", source: "current | torque: whether the motor joints' effort is phase current [A] or shaft torque [N m] (ros2_control's effort interface; then divided by motor.torque_constant, eq. 1)"}
qos:
  profile: {value: car, unit: "-", source: "lockstep | car (edtsc_common/qos.py). car, the default of a bare ros2 run: sensor inputs subscribed best effort + volatile (REP 2003), internal topics reliable + volatile, the motor command reliable depth 1 with a two-period deadline: matches a car's drivers and ros2 bag play. The SIL launcher sets lockstep (reliable, transient local, 1000 deep: lossless, as the lockstep graph needs)"}
sync:
  policy: {value: latest, unit: "-", source: "exact | latest (edtsc_common/stamp_sync.py). latest, the default of a bare ros2 run: each node's trigger input (node_specs.py) starts a step with the newest sample of every other input, because a car's drivers stamp each sensor with its own clock. The SIL launcher sets exact in lockstep (identical stamps, deterministic) and latest in realtime"}
  max_age: {value: 0.01, unit: s, source: "Chosen: two control periods. A sample further than this from the trigger's stamp is stale (the step is not computed on it and is counted); issue 15's fallback window is also two periods"}
watchdog:
  input_timeout: {value: 0.0075, unit: s, source: "Chosen, as fallback.input_timeout: 1.5 control periods. Each core node's input watchdog (core_node.py, edtsc_common/watchdog.py): an input whose last good sample is older is stale, and the node's '<name>/inputs' status on /diagnostics goes ERROR naming it"}
  report_period: {value: 0.2, unit: s, source: "Chosen: the period of the watchdog's timer (node clock). A stale input is reported within 0.2 s, and repeated while it lasts, so a starved node is seen, not silent; a healthy node publishes nothing extra"}
command:
  engaged: {value: false, unit: "-", source: "Integrator state at start-up (core_node.py): false, a car's default, passes the driver's differential command through until a call of /integrator/engage (std_srvs/SetBool) engages run.mode's corrections; the SIL launcher sets true (the run starts engaged, as it always has)"}
  interface: {value: voltage, unit: "-", source: "voltage | current (issue 14). voltage: the integrator's /motors/voltage_command drives the motors (the paper's terminal volts; the SIL as it always was). current: the integrator also publishes /motors/current_command (edtsc_msgs/MotorCurrent), per-motor current set-points I* from the same control law through the motor model (eqs 1-2, edtsc_control/current_command.py), for an inverter that closes its own current loop; the SIL plant then takes those (edtsc_plant/current_loop.py: a deadbeat current loop on the motor model inside the inverter's current window) and ignores the volts. Fixed at start-up (a change of topic is a rebuild of the graph, not a parameter step)"}

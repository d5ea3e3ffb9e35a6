# Today's literal reading of the paper's control (the defaults of config/control.yaml before the issue-12
# redesign, commit 0374ae2): the FIS fed by the raw yaw-rate error, no integral action, no reference
# feedforward, no slip PID under the FIS, the yaw PI with the full eq. 23 compensation. Load it with
# `--params config/presets/paper.yaml` to reproduce the README's earlier Table IV comparison
# (tests/control/test_paper_preset.py checks that within a point). Dotted keys, plain values.
yaw_controller.proportional_gain: 1500.0
yaw_controller.integral_gain: 9375.0
yaw_controller.max_yaw_moment: 1000.0
yaw_controller.lateral_moment_compensation: 1.0
yaw_controller.friction_coefficient: 1.3
yaw_controller.min_speed: 3.0
yaw_controller.critical_speed_min: 60.0
yaw_controller.cornering_stiffness_min: 2000.0
yaw_controller.cornering_stiffness_max: 100000.0
yaw_controller.nominal_cornering_stiffness_front: 13000.0
yaw_controller.nominal_cornering_stiffness_rear: 21000.0
yaw_controller.speed_source: front_wheels
yaw_controller.yaw_rate_source: imu
slip_controller.slip_ratio_reference: 0.1
slip_controller.proportional_gain: 20.0
slip_controller.integral_gain: 400.0
slip_controller.derivative_gain: 0.04
slip_controller.derivative_filter_time_constant: 0.02
slip_controller.max_voltage_correction: 100.0
slip_controller.throttle_threshold: 0.02
slip_controller.min_speed: 0.5
integrator.max_steering_angle: 0.6
integrator.longitudinal_slip_stiffness: 15000.0
fis.gain: 0.25
fis.traction_gain: 0.5
fis.full_scale_current: 250.0
fis.yaw_rate_error_range: 0.7
fis.slip_ratio_range: 0.4
fis.min_speed: 0.5
fis.yaw_integral_gain: 0.0
fis.reference_feedforward_time: 0.0
fis.reference_feedforward_speed_exponent: 0.0
fis.yaw_integral_leak_time: 0.0
fis.yaw_integral_reference_share: 0.0
fis.reference_rate_filter_time_constant: 0.02
fis.yaw_error_filter_time_constant: 0.0
fis.slip_pid_weight: 0.0
fis.schedule_reference_speed: 20.0
fis.schedule_speed_exponent: 0.0
fis.output_points: 401
fis.ambiguous_n_reading: NS
fis.yaw_rate_error.nl: [-1.5, -1.0, -0.5]
fis.yaw_rate_error.ns: [-1.0, -0.5, 0.0]
fis.yaw_rate_error.z: [-0.5, 0.0, 0.5]
fis.yaw_rate_error.ps: [0.0, 0.5, 1.0]
fis.yaw_rate_error.pl: [0.5, 1.0, 1.5]
fis.slip_ratio.vs: [-0.25, 0.0, 0.25]
fis.slip_ratio.s: [0.0, 0.25, 0.5]
fis.slip_ratio.m: [0.25, 0.5, 0.75]
fis.slip_ratio.l: [0.5, 0.75, 1.0]
fis.slip_ratio.vl: [0.75, 1.0, 1.25]
fis.correction.nl: [-1.5, -1.0, -0.5]
fis.correction.ns: [-1.0, -0.5, 0.0]
fis.correction.z: [-0.5, 0.0, 0.5]
fis.correction.ps: [0.0, 0.5, 1.0]
fis.correction.pl: [0.5, 1.0, 1.5]

# Rear motor current (torque) set-points I*_l and I*_r for torque-controlled inverters (command.interface: current).
# Topic /motors/current_command, 200 Hz, beside /motors/voltage_command: the same control law's command turned
# into the current it drives through the motor model (paper eqs 1-2; edtsc_control/current_command.py). The shaft
# torque asked is K_t I* (motor.torque_constant).
uint8 LIMIT_LEFT=1                  # the left set-point was clamped to +-motor.max_current
uint8 LIMIT_RIGHT=2                 # the right set-point was clamped to +-motor.max_current
uint8 NON_FINITE=4                  # a non-finite input: zero current (zero torque) sent instead
std_msgs/Header header              # stamp: sim time of the control step whose measurements produced it
float64 left                        # [A] left rear motor phase current set-point, positive = drive forward
float64 right                       # [A] right rear motor phase current set-point, positive = drive forward
uint8 limits                        # [-] bit set of the constants above
uint64 run_token                    # [-] the run's command token, as MotorVoltage.run_token: the plant applies only its run's set-points

# Motor terminal voltage commands V_cmd,l and V_cmd,r (paper eq. 44 as modified by the FIS).
# Topic /motors/voltage_command, 200 Hz: the only input that moves the simulated car.
std_msgs/Header header      # stamp: sim time of the control step whose measurements produced it
float64 left                # [V] left rear motor, positive = drive forward; saturated to the supply limit
float64 right               # [V] right rear motor, positive = drive forward; saturated to the supply limit
# Command integrity (issue 15): the run token of the integrator that published it (config run.command_token,
# edtsc_common/command_token.py). The plant applies only commands carrying its own token and counts the others on
# /diagnostics, because rclpy's MessageInfo names no publisher (no GID) and SROS2 is not available here. 0: the
# publisher claims no token (a plant started with token 0 checks nothing). Not a secret: a guard against a second,
# unintended publisher on the topic, not against an attacker (that is SROS2's job on a full install, README).
uint64 run_token

# The Mamdani FIS integrator's inputs and outputs (paper section IV-E, Table II). Topic /control/fis, 200 Hz.
# Bits of gate_limits: which of the command gate's limits bound the step's /motors/voltage_command
# (edtsc_control/command_gate.py; 0 = the command left the gate as the control law asked)
uint8 GATE_CORRECTION_LEFT=1        # the correction bound Z(v) I_corr(v) around the differential command
uint8 GATE_CORRECTION_RIGHT=2
uint8 GATE_SLEW_LEFT=4              # the per-step slew limit gate.max_voltage_step
uint8 GATE_SLEW_RIGHT=8
uint8 GATE_CURRENT_LEFT=16          # the inverter's current window K_b omega_m +- R I_max, or the supply limit
uint8 GATE_CURRENT_RIGHT=32
uint8 GATE_NON_FINITE=64            # a non-finite command or input was replaced (zero torque, or the last output held)
# Values of fallback_level: the integrator's fallback chain at this step (edtsc_control/fallback.py, issue 15)
uint8 LEVEL_NORMAL=0                # the controller's command (run.mode)
uint8 LEVEL_DIFFERENTIAL=1          # a yaw, slip or traction input stale or non-finite: the differential action alone
uint8 LEVEL_ZERO_TORQUE=2           # the driver input or the wheel speeds stale or non-finite: ramp to zero torque
uint8 LEVEL_RECOVERY=3              # the causes gone for fallback.recovery_time: rate-limited back to the target level
std_msgs/Header header              # stamp: sim time of the measurements it was computed from
float64 correction_left             # [-] normalised corrective voltage factor V_corr,l in [-1, 1]
float64 correction_right            # [-] normalised corrective voltage factor V_corr,r in [-1, 1]
float64 input_yaw_rate_error        # [-] normalised yaw-rate error as the FIS saw it, in [-1, 1]
float64 input_slip_ratio_left       # [-] normalised left slip ratio as the FIS saw it, in [0, 1]
float64 input_slip_ratio_right      # [-] normalised right slip ratio as the FIS saw it, in [0, 1]
uint8 gate_limits                   # [-] bit set of the GATE_* constants above
uint8 fallback_level                # [-] one of the LEVEL_* constants above: per step, so that a realtime run's
                                    #     fallback is seen command by command, not only on the /diagnostics timer

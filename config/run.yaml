# Settings of one SIL run (edtsc sim sets them from its options; --set run.KEY=VALUE works too).
run:
  mode: {value: fis, unit: "-", source: "integrator mode: off (differential action only, the paper's 'without FIS' baseline) | independent (yaw PI + slip PID summed naively) | fis (the paper's FIS integration)"}
  clock: {value: lockstep, unit: "-", source: "lockstep: the plant integrates step k+1 only after the command stamped k arrived (deterministic); realtime: 200 Hz wall-clock timer, latest command"}
  seed: {value: 1, unit: "-", source: "seed of the sensor-noise generator (numpy default_rng)"}
  duration: {value: 0.0, unit: s, source: "sim time to run; 0 = the scenario's own duration"}
  command_timeout: {value: 5.0, unit: s, source: "lockstep: longest wall-clock wait for the command of a step before the plant gives up with a diagnostic (generous: the first steps include numba warm-up in the other processes)"}
  realtime_deadline: {value: 0.005, unit: s, source: "realtime: a command older than one control period at the plant's tick counts as a missed deadline"}
  command_token: {value: -1, unit: "-", source: "Command integrity (issue 15, edtsc_common/command_token.py): the token the integrator stamps on every /motors/voltage_command and the only one the plant applies (others rejected and counted on /diagnostics). -1: derived from the run (low 63 bits of SHA-256 of edtsc-sil/scenario/mode/seed), so both engines agree and lockstep bags reproduce; 0: no token, no check; 1..2^63-1: that token (ROS integer parameters are int64). Chosen because rclpy 7.1.6 gives no publisher GID and SROS2 is not installed here; not a secret"}

# Tuned pd gains (hdd_tools.experiments.tuner): Te = 50 us, de+nm, seed 1, maxiter 10.
# Cost J over step, inertia, inertia_minus, disturbance, sine: Table 1 77.54 -> 11.88 (248 evaluations, 2 s). See docs/tuning.md.
# Made by: bash bringup_scripts/run_tuning.sh
# Use: python bringup_scripts/run_scenario.py --scenario step --params-file <this file>
hdd_controller:
  ros__parameters:
    controller_type: pd
    pd:
      kp: 14127900.0
      kd: 6884.56

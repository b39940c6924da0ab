# Tuned rise_nn gains (hdd_tools.experiments.tuner): Te = 50 us, de+nm, seed 1, maxiter 12.
# Cost J over step, inertia, inertia_minus, disturbance, sine: Table 1 41.83 -> 15.15 (824 evaluations, 6 s). See docs/tuning.md.
# Made by: bash bringup_scripts/run_tuning.sh
# Use: python bringup_scripts/run_scenario.py --scenario step --params-file <this file>
hdd_controller:
  ros__parameters:
    controller_type: rise_nn
    nn:
      enabled: true
      K: 1492770.0
      kappa: 0.000574002
      width: 0.615726
    rise:
      alpha1: 1801.35
      alpha2: 2110.43
      ks: 6901.81
      beta1: 20.4097

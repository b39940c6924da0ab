# The IEEJ/NSS HDD benchmark plant (docs/hdd-benchmark.md), track following (reference 0), every disturbance on,
# 10 revolutions of 220 sectors. PD gains: the grid search's (docs/hdd-benchmark.md section 7), stable on
# every variation of parameter set 1; the RISE-NN and PID defaults are the paper plant's and are not.
hdd_plant:
  ros__parameters:
    plant_model: hdd_benchmark
    sample_time: 3.787878787878788e-05
    num_samples: 2200
hdd_controller:
  ros__parameters:
    sample_time: 3.787878787878788e-05
    reference.type: step
    reference.target: 0.0
    pd.kp: 5000.0
    pd.kd: 4.0
    derivative_cutoff_hz: 3000.0

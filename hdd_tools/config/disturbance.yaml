# Paper scenario 2: 1 um step with a persistent input disturbance w_in = -3 mV from t = 0 and an output
# impulse of 0.3 um at t = 40 ms (rectangular, 0.25 ms wide; the paper's 40 ms reading, see docs), 60 ms.
hdd_plant:
  ros__parameters:
    num_samples: 1200
    input_disturbance.kind: constant
    input_disturbance.amplitude: -0.003
    output_disturbance.amplitude: 3.0e-07
    output_disturbance.time: 0.04
    output_disturbance.width: 0.00025
hdd_controller:
  ros__parameters:
    reference.type: step
    reference.target: 1.0e-06

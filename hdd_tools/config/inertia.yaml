# Paper scenario 3: 1 um step with the true inertia 80% above the nominal one (M = 1.8), 40 ms.
hdd_plant:
  ros__parameters:
    num_samples: 800
    inertia_error: 0.8
hdd_controller:
  ros__parameters:
    reference.type: step
    reference.target: 1.0e-06

# Paper scenario 1b: 1 um step, Table 1 step gains (the controller's defaults), measurement noise, 30 ms.
hdd_plant:
  ros__parameters:
    num_samples: 600
hdd_controller:
  ros__parameters:
    reference.type: step
    reference.target: 1.0e-06

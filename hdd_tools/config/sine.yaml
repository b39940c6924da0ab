# Paper scenario 1a: qd = 2 sin(200 pi t) um (100 Hz, Table 1's reading), Table 1 sine gains, 40 ms.
hdd_plant:
  ros__parameters:
    num_samples: 800
hdd_controller:
  ros__parameters:
    reference.type: sine
    reference.amplitude: 2.0e-06
    reference.frequency: 100.0
    rise.alpha1: 3000.0
    rise.alpha2: 2900.0
    rise.ks: 1850.0
    rise.beta1: 1.0
    pd.kp: 2.0e+07
    pd.kd: 1000.0

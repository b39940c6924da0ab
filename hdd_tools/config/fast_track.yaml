# Beyond the paper: a fast periodic track where the head slides, so the friction the NN is
# meant to learn is the full LuGre sliding friction, not the presliding spring. qd = 20 sin(80 pi t) um (40 Hz):
# peak |qd'| = 5.0 mm/s = 5 vs (the Stribeck velocity), so the head crosses zero velocity and slides through the
# Stribeck dip twice per period, and 20 um > fs/s0 = 15 um of bristle deflection. u_max = 20 V so that the
# actuator is not the limit (peak inertial + friction force ~2.5 N, but the start from rest asks for more: with
# u_max = 3 V RISE's integral winds up and the run diverges, with or without the NN). Table 1 step gains, 200 ms.
# Measured (in process, Te = 50 us, RMS e1 over 100-200 ms): NN off 75.95 nm; NN on (K = 5e6, the default)
# 75.74 nm; K = 2e7, kappa = 1e-5: 75.15 nm; K = 5e7: 73.97 nm; K = 1e8, kappa = 1e-6: 72.62 nm (-4.4 %, with
# |F_hat| up to 3.2 V). The RISE integral already cancels the friction the NN could learn.
hdd_plant:
  ros__parameters:
    num_samples: 4000
    u_max: 20.0
hdd_controller:
  ros__parameters:
    u_max: 20.0
    reference.type: sine
    reference.amplitude: 2.0e-05
    reference.frequency: 40.0

# True plant state at t_k (not measurable on a real drive), published by the plant.
builtin_interfaces/Time stamp   # simulated time t_k
uint64 sample                   # sample index k
float64 q                       # head position [m]
float64 q_dot                   # head velocity [m/s]
float64 z                       # LuGre bristle deflection [m]
float64 friction                # LuGre friction force F [N]
float64 w_in                    # input disturbance added to the command [V]
float64 w_out                   # output disturbance added to the measurement [m]
float64 noise                   # measurement noise added to y [m]
float64 u_applied               # command applied over [t_(k-1), t_k), after the actuator limit [V]

# Measured head position of sample k, published by the plant: y = q + w_out + noise.
builtin_interfaces/Time stamp   # simulated time t_k = k * sample_time
uint64 sample                   # sample index k of the lock-step loop
float64 sample_time             # plant's sample time Te [s]; the controller refuses to run on a mismatch
float64 y                       # measured position [m]

# VCM command answering the measurement of sample k, published by the controller.
builtin_interfaces/Time stamp   # simulated time t_k of the measurement it answers
uint64 sample                   # sample index k it answers
float64 sample_time             # controller's sample time Te [s]; the plant refuses to run on a mismatch
float64 u                       # saturated command [V]; with u_inputs, the first of them (the one recorded as u_k)
float64 u_raw                   # command before saturation [V]
bool saturated                  # true when |u_raw| exceeded the limit
float64[] u_inputs              # the commands of the plant's inputs within this sample (multirate plants: one per input sub-sample, in time order); empty = u for the whole sample

# Internal state of the controller after computing the command of sample k.
builtin_interfaces/Time stamp   # simulated time t_k
uint64 sample                   # sample index k
string controller_type          # "rise_nn" or "pd"
float64 qd                      # reference position [m]
float64 qd_dot                  # reference velocity [m/s]
float64 qd_ddot                 # reference acceleration [m/s^2]
float64 y                       # measurement used [m]
float64 e1                      # tracking error qd - y [m]
float64 e1_dot                  # filtered derivative of e1 [m/s]
float64 e2                      # filtered error e1_dot + alpha1 e1 [m/s] (0 for PD)
float64 mu                      # RISE feedback term (PD output for PD) [V]
float64 nn_output               # NN feedforward term F_hat [V] (0 for PD)
float64 weight_norm             # Euclidean norm of the NN output weights W
float64[] weights               # NN output weights W (bias first; empty for PD)
float64 u_raw                   # command before saturation [V]
float64 u                       # saturated command [V]

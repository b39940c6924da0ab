"""Model-based controller design for the HDD benchmark plant (LQG/H2, multi-model, RRO peaks): plain modules on
numpy, scipy and python-control that write controller_type state_space files (hdd_controller_pkg.state_space)."""

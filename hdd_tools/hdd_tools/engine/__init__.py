"""Simulation engine: in-process and batch runs of the lock-step loop on the shared compiled kernels."""

"""Experiments: the paper study, the gain tuner and its report, the seek and benchmark studies, the
PES tuner and the Monte-Carlo sweeps."""

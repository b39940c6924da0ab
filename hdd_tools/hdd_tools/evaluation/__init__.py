"""Evaluation: metrics, scoring from bags, the paper study, the tuner, reports and plots."""

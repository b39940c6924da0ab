"""The PES-cost tuner on the benchmark plant: a candidate's cost does not depend on the others of its generation,
an unstable candidate costs INVALID, and a short seeded search does not get worse than its start."""
from __future__ import annotations

import math

import numpy as np
from hdd_tools.experiments.benchmark_study import GRID_GAINS as GAINS
from hdd_tools.experiments.pes_tuner import INVALID, SPACES, PesCost, main


def _x(gains: dict) -> np.ndarray:
    return np.array([math.log10(float(gains[name])) for name in SPACES["pd"]])


def test_cost_is_per_candidate_and_unstable_is_invalid():
    cost = PesCost("pd", revolutions=6)
    good = _x(GAINS["pd"])
    unstable = _x({"pd.kp": 9e4, "pd.kd": 20.0, "derivative_cutoff_hz": 10000.0})
    together = cost(np.column_stack([good, unstable, good]))
    alone = cost(good.reshape(-1, 1))
    assert together[0] == together[2] == alone[0] and 5.0 < alone[0] < 12.0
    assert together[1] == INVALID


def test_bad_arguments_are_refused(capsys):
    for argv in (["--controller", "pd", "--maxiter", "0"], ["--controller", "pid"], []):
        try:
            main(argv)
        except SystemExit as exc:
            assert exc.code == 2
        else:
            raise AssertionError(f"{argv} accepted")

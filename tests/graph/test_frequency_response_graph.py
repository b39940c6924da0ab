"""A short node-graph run with the controller's multisine excitation records a bag from which the plant's
frequency response is estimated (the excitation rebuilt from the recorded parameters and checked against the
recorded fields) within 1 dB and 5 deg of the linearised LuGre VCM's, in the band where the loop is measured
well."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_tools.analysis.frequency_response import from_input_excitation
from hdd_tools.analysis.frequency_response_bag import read_loop
from hdd_tools.analysis.frequency_response_models import deviation, vcm_loop
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.composed import run_composed

PERIOD = 256
PERIODS = 8


@pytest.mark.slow
def test_plant_estimated_from_a_node_graph_bag(ros_domain, tmp_path):
    n = PERIOD * (PERIODS + 1)
    cfg = build_run_config("step", "pd", overrides=[
        "pd.kp:=14127900.0", "pd.kd:=6884.56", "reference.target:=0.0", f"num_samples:={n}",
        "excitation.kind:=multisine", "excitation.amplitude:=1.2", "excitation.f_min:=100.0",
        "excitation.f_max:=3000.0", f"excitation.period:={PERIOD}", f"excitation.duration:={n * 5e-5}"])
    result = run_composed(cfg, tmp_path / "run", record=True, timeout=300)
    rec = read_loop(result.bag, skip=PERIOD)
    assert rec.point == "input" and len(rec.r) == PERIOD * PERIODS
    assert 0.0 <= rec.reconstruction_error <= 1e-9 * np.max(np.abs(rec.r))
    est = from_input_excitation(rec.r, rec.u[:, 0], rec.y, rec.sample_time, PERIOD)
    excited = np.zeros(len(est.P.frequency), dtype=bool)
    excited[rec.excitation.bins()] = True
    assert excited.sum() == 37  # bins 1 / (256 Te) = 78.1 Hz apart from 156 to 2969 Hz
    analytic = vcm_loop(rec.plant, rec.controller, est.P.frequency)
    d = deviation(est.P, analytic.P, excited)
    assert d.coherent_fraction > 0.9, d
    assert d.within(1.0, 5.0), d
    assert not deviation(est.P, 1.2 * analytic.P, excited).within(1.0, 5.0)  # a 1.6 dB error is seen

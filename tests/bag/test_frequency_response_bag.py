"""Reading a frequency-response run back from its bag: a bag without an excitation, or whose recorded fields do
not carry the excitation its parameters describe, is refused; the PES spectrum of a bag is that of its recorded
PES (the node-graph case: tests/graph/test_frequency_response_graph.py)."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.analysis.frequency_response_bag import RecordingError, read_loop
from hdd_tools.analysis.frequency_response_pes import bag_pes_spectrum
from hdd_tools.analysis.pes import transient_samples
from hdd_tools.analysis.pes_spectrum import pes_spectrum

EXCITED = {"controller.excitation.kind": "multisine", "controller.excitation.amplitude": "0.1",
           "controller.excitation.f_min": "100.0", "controller.excitation.f_max": "4000.0",
           "controller.excitation.period": "64", "controller.excitation.duration": "1.0",
           "controller.sample_time": "0.0001", "plant.sample_time": "0.0001"}


def test_a_bag_without_excitation_is_refused(tmp_path, synth):
    synth.write_run(tmp_path / "run", custom={"scenario": "step", "controller_type": "rise_nn"})
    with pytest.raises(RecordingError, match="no excitation"):
        read_loop(tmp_path / "run")


def test_a_bag_whose_fields_do_not_carry_its_excitation_is_refused(tmp_path, synth):
    # The synthetic run's u_raw - mu is 0.1 u, not the multisine its parameters describe.
    synth.write_run(tmp_path / "run", custom={"scenario": "step", **EXCITED})
    with pytest.raises(RecordingError, match="differs from the one of the parameters"):
        read_loop(tmp_path / "run")


def test_pes_spectrum_of_a_bag_is_that_of_its_recorded_pes(tmp_path, synth):
    n = 1200
    target = 0.3 * TRACK_PITCH  # the synthetic run steps to it: its PES decays from -0.3 tracks
    truth = synth.write_run(tmp_path / "run", n=n, target=target, wn=300.0, zeta=0.05,
                            custom={"scenario": "benchmark"})
    got = bag_pes_spectrum(tmp_path / "run")
    pes = 100.0 * (truth["y"] - target) / TRACK_PITCH  # PES = (y - qd) / pitch, in % of the track
    want = pes_spectrum(pes, synth.TE, SECTORS_PER_REVOLUTION, transient_samples(synth.TE))
    assert got.revolutions == (n - transient_samples(synth.TE)) // SECTORS_PER_REVOLUTION
    assert got.spectrum.nrpe_cumulative_3sigma[-1] > 1.0  # a PES of a few % of the track, not zeros
    # Equal but for the rounding of y - qd (in the bag) against y - target (here): bins 1e-15 of the peak apart.
    for a, b in ((got.spectrum.nrpe_psd, want.nrpe_psd), (got.spectrum.rpe_power, want.rpe_power)):
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * np.max(b))
    assert got.nrpe_3sigma == pytest.approx(want.nrpe_3sigma, rel=1e-12)

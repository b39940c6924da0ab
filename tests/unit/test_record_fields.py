"""The batch engine's selection of recorded fields and its packing of runs that differ in their seed only."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.run_config import build_run_config

N = 200
FIELDS = ("y", "u", "q", "q_dot", "z", "e1", "weight_norm")


def _runs(controller: str, extra: list[list[str]]) -> list:
    return [build_run_config("step", controller, overrides=[f"num_samples:={N}", *o]).physics() for o in extra]


@pytest.mark.parametrize("controller", ["pd", "rise_nn"])
def test_selected_fields_keep_their_bits_and_the_others_read_nan(controller):
    runs = _runs(controller, [[f"noise.seed:={s}"] for s in range(70)])  # two blocks of runs
    full = simulate_batch(runs, workers=2)
    some = simulate_batch(runs, workers=2, fields=FIELDS)
    for name in FIELDS:
        assert np.array_equal(getattr(some, name), getattr(full, name)), name
    assert np.isnan(some.friction).all() and np.isnan(some.mu).all() and not some.saturated.any()
    assert some.friction.shape == full.friction.shape and not some.friction.flags.writeable
    assert np.array_equal(some.final_weights, full.final_weights)
    assert np.array_equal(some.row(3).u, full.row(3).u) and np.array_equal(some.t, full.t)


def test_selected_fields_of_a_diverged_run_are_nan_from_its_divergence():
    runs = _runs("pd", [["noise.seed:=1"], ["pd.kp:=1e12", "u_max:=1e300"]])
    full = simulate_batch(runs)
    some = simulate_batch(runs, fields=("y", "u"))
    k = int(full.diverged_at[1])
    assert some.diverged_at.tolist() == full.diverged_at.tolist() and 0 < k < N
    assert np.array_equal(some.y, full.y, equal_nan=True) and np.array_equal(some.u, full.u, equal_nan=True)
    assert np.isnan(some.u[1, k:]).all() and np.isfinite(some.y[1, k:k + 1]).sum() == 0
    assert np.isfinite(some.y[1, :k]).all()


def test_unknown_or_repeated_fields_are_refused():
    runs = _runs("pd", [[]])
    with pytest.raises(ValueError, match="'speed' is not a recorded field"):
        simulate_batch(runs, fields=("y", "speed"))
    with pytest.raises(ValueError, match="given twice"):
        simulate_batch(runs, fields=("y", "y"))


def test_runs_differing_in_a_value_type_are_validated_each():
    # The seed-only fast path of the packing compares values and their types: an int parameter given as 4.0
    # after a run with 4 must still be refused, as a run alone is.
    base = _runs("pd", [[]])[0]
    runs = [base, ({**base[0], "noise.seed": 7}, base[1]), ({**base[0], "substeps": 4.0}, base[1])]
    with pytest.raises(ValueError, match="run 2: .*substeps"):
        simulate_batch(runs)
    seeds = simulate_batch([({**base[0], "noise.seed": s}, base[1]) for s in (3, 4, 3)])
    assert np.array_equal(seeds.y[0], seeds.y[2]) and not np.array_equal(seeds.y[0], seeds.y[1])


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a):
        return bool(np.isnan(b))
    return a == b


def test_tuner_costs_from_its_fields_equal_those_from_every_field(monkeypatch):
    from hdd_tools.experiments import tuner

    population = [tuner.TABLE1["rise_nn"], {**tuner.TABLE1["rise_nn"], "rise.ks": 900.0},
                  {**tuner.TABLE1["rise_nn"], "nn.K": 1e12}]
    scenarios = ("step", "disturbance", "sine")
    selected = tuner.evaluate_population("rise_nn", population, scenarios, online=False)
    monkeypatch.setattr(tuner, "COST_FIELDS", None)
    every = tuner.evaluate_population("rise_nn", population, scenarios, online=False)
    assert _same(selected, every) and selected[0]["scenarios"]["disturbance"]["m.recovery_ms"] > 0

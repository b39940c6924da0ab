"""hdd_common: saturation, simulated time, parameter specs, params files."""

import math

import pytest

from hdd_common.param_spec import ParamSpec, validate
from hdd_common.params_file import (
    ParamsFileError,
    dump_params_file,
    load_params_file,
    params_for_node,
    parse_params_text,
)
from hdd_common.saturation import sat
from hdd_common.sim_time import sample_at, sample_time_ns, stamp_at, time_at


def test_sat_clips_and_passes() -> None:
    assert sat(20.0, 3.0) == 3.0
    assert sat(-4.5, 3.0) == -3.0
    assert sat(1.25, 3.0) == 1.25
    assert math.isnan(sat(math.nan, 3.0))


def test_stamps_are_exact_integers() -> None:
    assert sample_time_ns(5e-5) == 50_000
    assert stamp_at(0, 5e-5) == (0, 0)
    assert stamp_at(1, 5e-5) == (0, 50_000)
    assert stamp_at(20_000, 5e-5) == (1, 0)
    # 123456789 * 50000 ns = 6172839450000 ns exactly.
    assert stamp_at(123_456_789, 5e-5) == (6172, 839_450_000)
    assert sample_at(6172, 839_450_000, 5e-5) == 123_456_789
    assert time_at(3, 5e-5) == 3 * 5e-5


def _gain() -> ParamSpec:
    return ParamSpec("rise.ks", 1850.0, "RISE ks", "V s/m", min=0.0)


def test_param_spec_accepts_valid_values() -> None:
    spec = _gain()
    assert spec.check(1.0) is None
    assert spec.check(3) is None  # an int is fine for a float parameter
    assert ParamSpec("n", 3, "count", min=1).check(2) is None


@pytest.mark.parametrize(
    ("value", "fragment"),
    [(-1.0, ">= 0"), (math.nan, "not finite"), (math.inf, "not finite"), ("big", "expected a number"),
     (True, "expected a number")],
)
def test_param_spec_rejections_name_the_parameter(value: object, fragment: str) -> None:
    reason = _gain().check(value)
    assert reason is not None and reason.startswith("rise.ks:") and fragment in reason


def test_param_spec_int_choice_bool_rejections() -> None:
    assert "expected an integer" in ParamSpec("substeps", 4, "n", min=1).check(2.5)  # type: ignore[operator]
    choice = ParamSpec("reference.type", "step", "ref", choices=("step", "sine"))
    reason = choice.check("ramp")
    assert reason is not None and "reference.type" in reason and "step, sine" in reason
    assert "expected a bool" in ParamSpec("nn.enabled", True, "b").check(1)  # type: ignore[operator]
    strict = ParamSpec("sample_time", 5e-5, "Te", "s", min=0.0, min_exclusive=True)
    assert "> 0" in strict.check(0.0)  # type: ignore[operator]


def test_validate_unknown_and_consistency() -> None:
    specs = (ParamSpec("a", 1.0, "a", min=0.0), ParamSpec("b", 2.0, "b", min=0.0))
    assert validate(specs, {"a": 3.0}) == []
    assert validate(specs, {"c": 1.0}) == ["c: unknown parameter"]
    check = lambda v: [] if v["a"] <= v["b"] else ["a: must be <= b"]  # noqa: E731
    assert validate(specs, {"a": 3.0}, (check,)) == ["a: must be <= b"]
    # Cross checks only run once every single value is valid.
    assert validate(specs, {"a": -3.0}, (check,)) == [specs[0].check(-3.0)]


def test_params_file_good(tmp_path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    sample_time: 5.0e-5\n"
        "controller:\n  ros__parameters:\n    rise:\n      ks: 1850.0\n      alpha1: 1500\n"
        "    controller_type: pd\n"
    )
    files = load_params_file(path)
    assert files["controller"] == {"rise.ks": 1850.0, "rise.alpha1": 1500, "controller_type": "pd"}
    merged = params_for_node(files, "/controller")
    assert merged["sample_time"] == 5e-5 and merged["rise.ks"] == 1850.0
    # Dump then parse again gives the same flat values.
    assert parse_params_text(dump_params_file(files)) == files


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("a: [1, 2\n", "malformed YAML"), ("- 1\n- 2\n", "expected a mapping"),
     ("node:\n  params: {}\n", "no 'ros__parameters'"),
     ("node:\n  ros__parameters: 3\n", "must be a mapping")],
)
def test_params_file_bad(tmp_path, text: str, fragment: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ParamsFileError) as info:
        load_params_file(path)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_params_file_missing(tmp_path) -> None:
    with pytest.raises(ParamsFileError, match="not found"):
        load_params_file(tmp_path / "nope.yaml")


def test_histogram_percentiles_hand_worked() -> None:
    from hdd_common.histogram import histogram_percentiles

    # 10 values: 4 in [0,1), 5 in [2,3), 1 in [9,10). Median: the 5th value lies in bin 2; p99 (9.9th) in bin 9.
    counts = [4, 0, 5, 0, 0, 0, 0, 0, 0, 1]
    assert histogram_percentiles(counts, (0.4, 0.5, 0.9, 0.99)) == [0.5, 2.5, 2.5, 9.5]
    assert all(math.isnan(x) for x in histogram_percentiles([0, 0], (0.5,)))


def test_latency_histogram_bins_microseconds_and_caps_the_last_bin() -> None:
    from hdd_common.histogram import LatencyHistogram

    hist = LatencyHistogram(bins=10)
    assert all(math.isnan(x) for x in hist.percentiles())
    for ns in (-1, 0, 999, 1000, 2500, 2999, 10_000, 5_000_000):  # -1: a sample advanced without a command
        hist.note(ns)
    assert list(hist.counts) == [2, 1, 2, 0, 0, 0, 0, 0, 0, 0, 2]  # the last bin holds 10 us and more
    assert hist.percentiles((0.25, 0.5, 1.0)) == [0.5, 2.5, 10.5]  # of 7: the 2nd, 4th and 7th value

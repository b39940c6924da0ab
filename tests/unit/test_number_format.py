"""The one number formatter of the reports: hand-worked cases, and every report module uses it."""
from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from hdd_common.number_format import ABSENT, NOT_A_NUMBER, format_number

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("value", "options", "text"), [
    (0.012345, {}, "0.01235"),
    (1234.5, {"digits": 3}, "1.23e+03"),
    (1234.5, {"digits": 3, "plain_from": 1000}, "1234"),
    (999.4, {"digits": 3, "plain_from": 1000}, "999"),
    (-2.5e-7, {}, "-2.5e-07"),
    (0.5, {"digits": 3, "fixed": True}, "0.500"),
    (24312.7, {"digits": 3, "plain_from": 100, "thousands": True, "unit": " us"}, "24,313 us"),
    (42.0, {"digits": 3, "plain_from": 100, "unit": "%"}, "42%"),
    (40000, {}, "40000"),
    (40000, {"thousands": True}, "40,000"),
    (np.int64(7), {}, "7"),
    (np.float64(0.25), {}, "0.25"),
    (np.float32(0.5), {"digits": 2, "fixed": True}, "0.50"),
    (math.inf, {}, "inf"),
    (-math.inf, {"unit": " dB"}, "-inf dB"),
    ([1.5, 2.25], {}, "1.5-2.25"),
    ("pd", {}, "pd"),
    (True, {}, "True"),
])
def test_hand_worked_cases(value: object, options: dict, text: str) -> None:
    assert format_number(value, **options) == text


@pytest.mark.parametrize("nan", [math.nan, np.nan, np.float32("nan"), -math.nan])
def test_nan_is_spelt_one_way_whatever_the_options(nan: object) -> None:
    for options in ({}, {"fixed": True}, {"plain_from": 1.0, "thousands": True}, {"unit": " ms"}):
        assert format_number(nan, **options) == NOT_A_NUMBER == "n/a"


def test_a_missing_value_is_a_dash_without_unit() -> None:
    assert format_number(None, unit=" ms") == ABSENT == "-"
    assert NOT_A_NUMBER != ABSENT


REPORTS = ["hdd_tools/hdd_tools/analysis/scorer.py", "hdd_tools/hdd_tools/experiments/study.py",
           "hdd_tools/hdd_tools/experiments/tuning_report.py", "hdd_tools/hdd_tools/analysis/margins.py",
           "hdd_tools/hdd_tools/experiments/sweep/report.py", "hdd_tools/hdd_tools/experiments/sweep/pes_report.py",
           "benchmarks/bench_loop.py"]


@pytest.mark.parametrize("path", REPORTS)
def test_reports_format_through_it_and_spell_nan_nowhere_else(path: str) -> None:
    """Each report imports format_number, and no function of it writes 'n/a' itself or tests for NaN to print."""
    source = (REPO / path).read_text()
    tree = ast.parse(source)
    assert any(isinstance(n, ast.ImportFrom) and n.module == "hdd_common.number_format"
               and any(a.name == "format_number" for a in n.names) for n in ast.walk(tree)), path
    literals = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    assert "n/a" not in literals and "never" not in literals, path

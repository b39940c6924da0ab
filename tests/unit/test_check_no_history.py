"""The history check (.ci/check_no_history.py) passes on the repository and finds what it is meant to find."""
from __future__ import annotations

from pathlib import Path

from scripts import load_script

check = load_script(".ci/check_no_history.py")


def test_the_repository_names_no_history() -> None:
    assert check.main() == 0


def test_a_hash_a_date_and_an_issue_are_found() -> None:
    assert check.findings("fixed in 2c000c2 on 2026-12-22, see issue 23") == [
        "a commit hash: 2c000c2", "a date: 2026-12-22", "an issue number: issue 23"]
    assert check.findings("Issues #7 and a full hash 2c000c2262a044b0bfc0415e7cf54ccd595e4f18") == [
        "a commit hash: 2c000c2262a044b0bfc0415e7cf54ccd595e4f18", "an issue number: Issues #7"]


def test_numbers_words_and_floats_are_not_history() -> None:
    for line in ("Ts = 3.787878787878788e-05 s", "mask 0x7ff0000000000000", "1234567 samples, 4096 runs",
                 "a decade, effaced", "sample_time:=3.787878787878788e-05", "the 2-core machine, 1e-12 m",
                 "pages 2024-2026", "the tissue 12", "commit `11e873a` of macs-lab/NSS-HDD-Benchmark"):
        assert check.findings(line) == [], line


def test_generated_blocks_are_skipped_and_python_comments_and_docstrings_are_read() -> None:
    doc = ("intro 1a2b3c4\n<!-- begin results:x (generated) -->\nat abcdef1234\n<!-- end results:x -->\n"
           "after issue 4\n")
    assert check.check_file(Path("d.md"), doc) == ["d.md:1: names a commit hash: 1a2b3c4",
                                                   "d.md:5: names an issue number: issue 4"]
    source = ('"""Module, made 2026-01-02."""\nX = "abcdef1234"  # see issue 9\n\n\ndef f():\n'
              '    """Since 1a2b3c4."""\n')
    assert check.check_file(Path("m.py"), source) == ["m.py:2: names an issue number: issue 9",
                                                      "m.py:1: names a date: 2026-01-02",
                                                      "m.py:6: names a commit hash: 1a2b3c4"]

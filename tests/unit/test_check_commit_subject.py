"""The commit-subject check (.ci/check_commit_subject.py) takes a short subject and refuses a long or run-on one."""
from __future__ import annotations

from pathlib import Path

from scripts import load_script

check = load_script(".ci/check_commit_subject.py")


def test_a_short_subject_with_a_body_passes() -> None:
    assert check.subject_problem("plant: one hold step\n\nThe fault and untrusted holds share it.\n") is None
    assert check.subject_problem("# a comment git strips\n\n" + "x" * 72 + "\n") is None


def test_a_long_subject_an_empty_message_and_a_run_on_body_are_refused() -> None:
    assert "73 characters" in check.subject_problem("y" * 73 + "\n\nbody")
    assert check.subject_problem("\n# only comments\n") == "the message is empty"
    assert "blank line" in check.subject_problem("subject\nbody right after it\n")


def test_the_message_file_of_the_commit_msg_hook_is_read(tmp_path: Path) -> None:
    good, bad = tmp_path / "good", tmp_path / "bad"
    good.write_text("bag: count from the summary\n")
    bad.write_text("z" * 100 + "\n")
    assert check.main([str(good)]) == 0
    assert check.main([str(bad)]) == 1

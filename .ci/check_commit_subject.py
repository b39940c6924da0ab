#!/usr/bin/env python3
"""A commit's subject line is at most 72 characters, with the detail in the body after a blank line.

    python .ci/check_commit_subject.py FILE     # a commit message file (the pre-commit commit-msg hook)
    python .ci/check_commit_subject.py          # the subject of HEAD (CI)

Exit 0 when the subject fits, 1 with the reason otherwise. Lines git strips (comments) are ignored.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

MAX_SUBJECT = 72


def subject_problem(message: str) -> str | None:
    """Why ``message``'s subject is refused, or None when it fits."""
    lines = [line for line in message.splitlines() if not line.startswith("#")]
    while lines and not lines[0].strip():
        lines.pop(0)
    if not lines:
        return "the message is empty"
    subject = lines[0]
    if len(subject) > MAX_SUBJECT:
        return f"the subject is {len(subject)} characters, more than {MAX_SUBJECT}: {subject[:MAX_SUBJECT]}..."
    if len(lines) > 1 and lines[1].strip():
        return "the subject is followed by a second line; leave a blank line before the body"
    return None


def main(argv: list[str]) -> int:
    if argv:
        message = Path(argv[0]).read_text(encoding="utf-8")
    else:
        log = subprocess.run(["git", "log", "-1", "--format=%B"], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parents[1])
        if log.returncode != 0:  # a source tree without git history (an sdist, an archive): nothing to check
            print("check_commit_subject: no git history here; skipped", file=sys.stderr)
            return 0
        message = log.stdout
    problem = subject_problem(message)
    if problem:
        print(f"check_commit_subject: {problem}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

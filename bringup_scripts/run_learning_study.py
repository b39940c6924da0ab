#!/usr/bin/env python3
"""Does the NN feedforward earn its place? Run the learning study and write docs/results/learning/.

Learning curves (RMS and peak tracking error per period) of long periodic runs on the batch engine's kernels:
the NN's parameters swept, the friction changed away from the paper's, ideal feedforwards and the tuned PD as
references, the weights' norm over K with and without leakage (hdd_tools.experiments.learning_study).

    python bringup_scripts/run_learning_study.py                 # default: 500 periods, 20 seeds; a few minutes
    python bringup_scripts/run_learning_study.py --periods 20 --seeds 3 --friction-seeds 2 --out /tmp/learning
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hdd_tools.engine.run_config import project_version
from hdd_tools.experiments.learning_report import write_report
from hdd_tools.experiments.learning_study import StudySize, run_study, summarize
from hdd_tools.experiments.learning_tasks import TASKS

REPO = Path(__file__).resolve().parent.parent


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    defaults = StudySize()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=_positive, default=defaults.periods,
                        help="periods per run (default %(default)s)")
    parser.add_argument("--seeds", type=_positive, default=defaults.seeds,
                        help="noise seeds per configuration of the sweep (default %(default)s)")
    parser.add_argument("--friction-seeds", type=_positive, default=defaults.friction_seeds,
                        help="noise seeds per configuration of the friction and stability parts "
                             "(default %(default)s)")
    parser.add_argument("--late", type=_positive, default=defaults.late,
                        help="last periods averaged as the late error (default %(default)s)")
    parser.add_argument("--tasks", nargs="+", choices=tuple(TASKS), default=list(defaults.tasks),
                        help="tasks to run (default: all)")
    parser.add_argument("--workers", type=_positive, default=2, help="threads (default %(default)s)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "results" / "learning",
                        help="output folder (default %(default)s)")
    args = parser.parse_args(argv)
    if args.seeds < 2 or args.friction_seeds < 2:
        parser.error("--seeds and --friction-seeds must be >= 2 (an interval needs two seeds)")
    size = StudySize(args.periods, args.seeds, args.friction_seeds, args.late, tuple(args.tasks))
    t0 = time.perf_counter()
    cells = run_study(size, args.workers, progress=lambda line: print(line, file=sys.stderr, flush=True))
    rows = summarize(cells, size)
    seconds = time.perf_counter() - t0
    command = "python bringup_scripts/run_learning_study.py" + ("" if argv is None and len(sys.argv) == 1 else
                                                                " " + " ".join(sys.argv[1:] if argv is None else argv))
    report = write_report(cells, rows, size, args.out, seconds, command, project_version())
    print(f"{report} ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

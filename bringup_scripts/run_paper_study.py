#!/usr/bin/env python3
"""The main job: the paper's four scenarios (and the ones beyond it) with PD and RISE-NN through the node graph,
recorded, scored, plotted and written up beside all 32 Table 2 cells with the stability margins of each loop (in
output/study/report.md unless --out says otherwise). --readme also rewrites the Table 2 block of docs/results/table2.md from it."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdd_tools.rostools.graph_runner import RunFailed
from hdd_tools.rostools.ros_domain import ensure_own_domain
from hdd_tools.engine.run_config import ConfigError
from hdd_tools.experiments.study import run_study, table2_markdown, write_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="output/study", help="output folder (%(default)s)")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="[NODE:]NAME:=VALUE",
                        help="override applied to every run (repeatable)")
    parser.add_argument("--force", action="store_true", help="re-run even where an identical bag exists")
    parser.add_argument("--composed", action="store_true",
                        help="run each scenario's nodes in one process (intra-process loop topics); same bags")
    parser.add_argument("--fresh-nodes", action="store_true",
                        help="start a plant and a controller process per run (default: once per sample time, driven "
                        "through their lifecycle transitions run by run; the same bags, docs/lifecycle.md)")
    parser.add_argument("--lanes", type=int, default=1, metavar="N",
                        help="N node graphs side by side, each a plant, a controller and a recorder on a ROS domain of "
                        "its own, taking the next run as each ends (default %(default)s; the same bags)")
    parser.add_argument("--readme", action="store_true",
                        help="then rewrite the Table 2 block of README.md from the report")
    args = parser.parse_args(argv)
    ensure_own_domain("run_paper_study")
    out = Path(args.out)
    try:
        scores = run_study(out, args.param, force=args.force, composed=args.composed,
                           nodes_once=not args.fresh_nodes, figures=True, lanes=args.lanes)
    except (ConfigError, RunFailed) as exc:
        print(f"run_paper_study: FAILED: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("run_paper_study: interrupted; every process stopped", file=sys.stderr)
        return 130
    report = write_report(out, scores, "bash bringup_scripts/run_paper_study.sh " + " ".join(argv or sys.argv[1:]),
                          margin_overrides=args.param)
    print()
    print(table2_markdown(scores))
    print(f"report: {report}")
    if args.readme:
        from update_readme_table import update_readme

        print(f"updated {update_readme(report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

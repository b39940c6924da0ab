#!/usr/bin/env bash
# The main job: sets up on first use (venv, ROS 2 wheels, colcon build), then runs the paper's study through
# the node graph and writes output/study/report.md. Arguments go to run_paper_study.py (--help).
set -o pipefail  # not -u: colcon's setup.bash reads unset variables
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$repo/bringup_scripts/env.sh"
[ "${HDD_ENV_OK:-0}" = 1 ] || exit 1
cd "$repo"
exec python bringup_scripts/run_paper_study.py "$@"

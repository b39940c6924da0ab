#!/usr/bin/env bash
# Tunes PD and RISE-NN gains in process (scipy differential evolution, Te = 50 us), writes
# hdd_tools/config/tuned_{pd,rise_nn}.yaml, verifies them through the nodes (one full node-graph run per file, the
# other scenarios composed) and writes docs/tuning.md (docs/tuning.md gives the time it took). Arguments go to
# run_tuning.py (--help).
set -o pipefail  # not -u: colcon's setup.bash reads unset variables
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$repo/bringup_scripts/env.sh"
[ "${HDD_ENV_OK:-0}" = 1 ] || exit 1
cd "$repo"
exec python bringup_scripts/run_tuning.py "$@"

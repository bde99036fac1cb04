#!/usr/bin/env bash
# The benchmark of issue #9: installs what is missing (the build's packages plus the peers'
# python3-torch, python3-open3d, python3-numpy), builds, and runs every stage side by side with
# its peer:
#   bodyslam bench all --json runs/bench/bench.json
# Extra arguments go to `bodyslam bench` (e.g. --long for the 500..5000-frame scaling curve,
# --set runtime.threads=2). Run it on a quiet machine: only ratios measured in one run mean much,
# and even those move when other jobs compete for the cores.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

bodyslam_install_missing python3-torch python3-open3d python3-numpy
bodyslam_build "$BODYSLAM_ROOT/build"
cd "$BODYSLAM_ROOT"
mkdir -p runs/bench
echo "== bodyslam bench all (load average: $(cut -d' ' -f1-3 /proc/loadavg))"
"$BODYSLAM_ROOT/build/bodyslam" bench all --json runs/bench/bench.json "$@"
echo "== report: $BODYSLAM_ROOT/runs/bench/bench.json"

#!/usr/bin/env bash
# Set up (idempotent) and run the main job: the H-path comparison of the embedded default scenario
# (fast, IC and MBDR x N = 1, 3 x the paper's model mismatch without and with output disturbance)
# through the ROS 2 node graph, each run recorded to a bag; prints the comparison table and writes
# bags/h_path/ (bags, report.json, report.csv, plots/). Extra arguments go to `dr-ugv scenario compare`.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
cd "$root"
out=bags/h_path
if [ -e "$out" ]; then
  stale="$out.previous"
  rm -rf "$stale" && mv "$out" "$stale" && echo "main: moved the previous results to $stale" >&2
fi
exec .venv/bin/dr-ugv scenario compare --out "$out" "$@"     # the installed h_path scenario

#!/usr/bin/env bash
# The rig's main job, today: the paper's 20 s route in closed loop (conventional DTC with VMSC,
# PI speed loops, electronic differential) in both mechanics modes, each run recorded to MCAP
# and analysed from its bag (metrics summary, metrics JSON, PNG plots under out/). The
# components run composed in one process; the ROS node graph (issue 4) takes over this job.
# Bootstraps the environment first if it is missing or stale. Extra arguments go to every run
# (e.g. --duration 2).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$RIG_ROOT"
out="${RIG_OUT:-$RIG_ROOT/out}"
"$RIG_VENV/bin/python" -m ev_rig.warmup
for mechanics in motor_only vehicle; do
  echo
  echo "=== paper route, $mechanics mechanics ==="
  "$RIG_VENV/bin/python" -m ev_rig.run --route paper_route --mechanics "$mechanics" \
    --out "$out/paper_route_${mechanics}_dtc_pi.mcap" --analyze "$@"
done

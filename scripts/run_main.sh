#!/usr/bin/env bash
# The rig's main job: the SIL run of the paper's 20 s route (Table 2) with every node as its own
# process (driver, electronic differential, two inverter controllers with conventional DTC and
# VMSC, the batched switching-level plant, the recorder), recorded to MCAP and analysed from the
# bag (metrics summary, JSON, PNG plots under out/). Then the same route in vehicle mechanics
# through the composed runner (the same components in one process, some twenty times faster
# than the graph), analysed the same way, the 3 x 3 controller comparison of the paper (python
# -m ev_rig.compare), the master-strategy study with two different motors on one inverter
# (python -m ev_rig.vmsc, under a minute), and WLTC class 3b in vehicle mechanics with the
# three control strategies side by side, energy per phase and the GTR 15 tolerance check
# (python -m ev_rig.wltp, the longest part). The README lists every output.
# Bootstraps the environment first if it is missing or stale. Extra arguments go to
# the graph run (e.g. --duration 2).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$RIG_ROOT"
out="${RIG_OUT:-$RIG_ROOT/out}"
"$RIG_VENV/bin/python" -m ev_rig.compose.warmup
echo
echo "=== SIL: paper route through the ROS graph (motor_only, the paper's mechanics) ==="
echo "    (under a minute: the graph runs at about real time on a 2-core machine)"
bash "$RIG_ROOT/ros2_ws/run_graph.sh" --route paper_route \
  --out "$out/paper_route_graph_motor_only_dtc_pi.mcap" "$@"
echo
echo "=== composed runner: paper route in vehicle mechanics ==="
"$RIG_VENV/bin/python" -m ev_rig.run --route paper_route --mechanics vehicle \
  --out "$out/paper_route_vehicle_dtc_pi.mcap" --analyze
echo
echo "=== the paper's comparison: 3 torque x 3 speed controllers, paper route (Table 3) ==="
"$RIG_VENV/bin/python" -m ev_rig.compare --out "$out/compare"
echo
echo "=== master strategies (VMSC, fixed front / rear, mean, max flux) where the two motors differ ==="
"$RIG_VENV/bin/python" -m ev_rig.vmsc --out "$out/vmsc"
echo
echo "=== WLTP: WLTC class 3b in vehicle mechanics, DTC + PI, DTFC + FL, DTNC + ANN ==="
"$RIG_VENV/bin/python" -m ev_rig.wltp --out "$out/wltp"

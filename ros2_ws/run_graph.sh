#!/usr/bin/env bash
# The whole graph for a scenario, every node its own process: starts them, waits for the run,
# stops every process it started, prints the metrics summary of the recorded bag.
#   ros2_ws/run_graph.sh [--route paper_route] [--mechanics vehicle] [--duration 2] [--out F]
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/../scripts/env.sh"
exec "$RIG_VENV/bin/python" -m ev_rig.graph "$@"

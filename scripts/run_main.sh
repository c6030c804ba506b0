#!/usr/bin/env bash
# The rig's main job. Today: the plant benchmark (both mechanics modes) and an open-loop demo of the
# four-motor plant that prints its results. It becomes the SIL run of the paper route as the
# controller and node issues land. Bootstraps the environment first if it is missing or stale.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$RIG_ROOT"
"$RIG_VENV/bin/python" -m ev_rig.warmup
"$RIG_VENV/bin/python" benchmarks/plant_benchmark.py "$@"
"$RIG_VENV/bin/python" -m ev_plant.demo --out "${RIG_OUT:-$RIG_ROOT/out/demo}"

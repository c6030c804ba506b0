#!/usr/bin/env bash
# The whole test suite. Bootstraps the environment first if it is missing or stale.
# Extra arguments go to pytest (e.g. `scripts/run_tests.sh tests/ev_plant -k inverter`).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh"
source "$here/env.sh"
cd "$RIG_ROOT"
# Style first: it is cheap and names the file and line.
"$RIG_VENV/bin/ruff" check src tests benchmarks examples
# Compile the kernels once, before the workers start, so they share one numba cache.
"$RIG_VENV/bin/python" -m ev_rig.compose.warmup
exec "$RIG_VENV/bin/python" -m pytest -n 2 "$@"

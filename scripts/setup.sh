#!/usr/bin/env bash
# Create (or refresh) the rig's virtual environment: pinned dependencies, the five ament_python
# packages installed editable, and their ament index markers. Idempotent: it does nothing when the
# stamp matches the requirement files and package manifests.
set -euo pipefail
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
cd "$RIG_ROOT"

PYTHON="${PYTHON:-python3}"
PACKAGES=(ev_common ev_plant ev_controllers ev_driver ev_rig)
stamp_file="$RIG_VENV/.rig-setup-stamp"
stamp="$(cat requirements.txt requirements-nodeps.txt constraints.txt src/*/setup.py src/*/package.xml \
  | sha256sum | cut -d' ' -f1)"

if [[ -f "$stamp_file" && "$(cat "$stamp_file")" == "$stamp" ]]; then
  exit 0
fi

if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)'; then
  echo "setup: Python 3.11 is required (the ROS 2 Jazzy wheels are built for it);" \
       "found $("$PYTHON" --version 2>&1). Set PYTHON=/path/to/python3.11." >&2
  exit 1
fi

echo "setup: creating the virtual environment in $RIG_VENV (about a minute on a fresh machine)"
[[ -x "$RIG_VENV/bin/python" ]] || "$PYTHON" -m venv "$RIG_VENV"
"$RIG_VENV/bin/python" -m pip install --quiet --upgrade pip
"$RIG_VENV/bin/python" -m pip install --quiet -r requirements.txt -c constraints.txt
# data-only packages, without the dependencies they would pull (the file says why)
"$RIG_VENV/bin/python" -m pip install --quiet --no-deps -r requirements-nodeps.txt
editable=()
for pkg in "${PACKAGES[@]}"; do editable+=(-e "src/$pkg"); done
"$RIG_VENV/bin/python" -m pip install --quiet --no-deps "${editable[@]}"

# Editable installs skip setup.py's data_files, so register what ament_index and `ros2 run`
# look for (the resource marker and package.xml) by hand, exactly where a wheel would put them.
for pkg in "${PACKAGES[@]}"; do
  install -D -m 644 "src/$pkg/resource/$pkg" \
    "$RIG_VENV/share/ament_index/resource_index/packages/$pkg"
  install -D -m 644 "src/$pkg/package.xml" "$RIG_VENV/share/$pkg/package.xml"
done

"$RIG_VENV/bin/python" - <<'PY'
import rclpy, numba, skfuzzy, torch, mcap_ros2  # noqa: F401  (fail here, not in a test)
import ev_common, ev_plant, ev_controllers, ev_driver, ev_rig  # noqa: F401
from ev_plant.devices import available_parts
assert available_parts(), 'the device data has no IGBT module'
PY
echo "$stamp" > "$stamp_file"
echo "setup: done"

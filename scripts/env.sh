# Environment shared by every script, test and CI run of the rig. Source it; do not execute it.
# DDS stays on this machine: discovery is limited to localhost and every run has its own domain.
RIG_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export RIG_ROOT
export RIG_VENV="${RIG_VENV:-$RIG_ROOT/.venv}"
if [ -n "${RIG_DDS_PROFILE:-}" ]; then
  # a Fast DDS profile of ros2_ws/config/dds (the graph launcher's --dds-profile): its
  # transports decide, and each keeps DDS on this machine (shared memory only, or UDPv4 bound
  # to 127.0.0.1); under LOCALHOST rmw_fastrtps would replace them by its own
  export FASTRTPS_DEFAULT_PROFILES_FILE="$RIG_DDS_PROFILE"
  export FASTDDS_DEFAULT_PROFILES_FILE="$RIG_DDS_PROFILE"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
else
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi
# A domain id per shell unless the caller chose one (0..101 are valid for FastDDS on Linux).
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 90) + 10 ))}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# ament_index must find the packages installed into the venv.
export AMENT_PREFIX_PATH="$RIG_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# One numba cache for every process of a run, so nodes and test workers compile once. Keyed on
# the rig's sources: numba checks only the file that defines a cached function, not the files
# of the functions it calls, so an edit of ev_controllers/dtc.py would leave DTFC's and DTNC's
# cached laws (dtfc.py, dtnc.py: unchanged) running the old estimator. Caches of other
# sources are pruned after a day.
_rig_src_key="$(cat "$RIG_ROOT"/src/*/ev_*/*.py 2>/dev/null | cksum | cut -d' ' -f1)"
if [ -z "${NUMBA_CACHE_DIR:-}" ]; then
  export NUMBA_CACHE_DIR="$RIG_ROOT/.cache/numba/$_rig_src_key"
  find "$RIG_ROOT/.cache/numba" -mindepth 1 -maxdepth 1 -type d ! -name "$_rig_src_key" \
    -mtime +0 -exec rm -rf {} + 2>/dev/null || true
fi
unset _rig_src_key
export PYTHONDONTWRITEBYTECODE=1

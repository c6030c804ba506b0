# Sourced by the per-node scripts: the rig environment (DDS on this machine, its own domain,
# the venv's ROS) and run_node, which starts a node with `ros2 run` when a ROS install that
# knows the package provides it, and the venv's Python module otherwise.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/../../scripts/env.sh"
CONFIG="${RIG_CONFIG_DIR:-$RIG_ROOT/ros2_ws/config}"

# params_args FILES: "--params-file F" for each file of a ':'-separated list (a layered set:
# later files override earlier ones key by key, as ROS 2 does with repeated --params-file).
params_args() {
  local IFS=:
  local f
  for f in $1; do printf '%s\n' --params-file "$f"; done
}
# The controllers' layered parameter files (the launcher sets the list for the mechanics mode).
mapfile -t CONTROLLER_PARAMS_ARGS < <(params_args "${RIG_CONTROLLER_PARAMS:-$CONFIG/controllers.yaml}")

# run_node PACKAGE EXECUTABLE MODULE [ros args...]
run_node() {
  local pkg="$1" exe="$2" module="$3"
  shift 3
  if command -v ros2 >/dev/null 2>&1 && ros2 pkg prefix "$pkg" >/dev/null 2>&1; then
    exec ros2 run "$pkg" "$exe" --ros-args "$@"
  fi
  exec "$RIG_VENV/bin/python" -m "$module" --ros-args "$@"
}

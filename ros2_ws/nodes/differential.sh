#!/usr/bin/env bash
# The electronic differential node. Extra arguments are ROS arguments.
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_controllers differential_node ev_controllers.differential_node \
  "${CONTROLLER_PARAMS_ARGS[@]}" "$@"

#!/usr/bin/env bash
# The electronic differential node. Extra arguments are ROS arguments.
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_controllers differential_node ev_controllers.differential_node \
  --params-file "${RIG_CONTROLLER_PARAMS:-$CONFIG/controllers.yaml}" "$@"

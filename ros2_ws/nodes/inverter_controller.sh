#!/usr/bin/env bash
# One inverter controller: inverter_controller.sh left|right [ROS arguments]. It runs in the
# namespace of its side (/left/inverter_controller).
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
side="${1:?usage: inverter_controller.sh left|right [ROS arguments]}"
shift
run_node ev_controllers inverter_controller_node ev_controllers.inverter_controller_node \
  -r "__ns:=/$side" "${CONTROLLER_PARAMS_ARGS[@]}" \
  -p "side:=$side" "$@"

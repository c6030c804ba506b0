#!/usr/bin/env bash
# The driver node. Extra arguments are ROS arguments: -p route:=wltc_class3b
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_driver driver_node ev_driver.driver_node \
  --params-file "${RIG_DRIVER_PARAMS:-$CONFIG/driver.yaml}" "$@"

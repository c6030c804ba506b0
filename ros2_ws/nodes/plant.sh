#!/usr/bin/env bash
# The plant node (time master). Extra arguments are ROS arguments: -p duration_s:=2.0
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_plant plant_node ev_plant.plant_node \
  --params-file "${RIG_PLANT_PARAMS:-$CONFIG/plant.yaml}" "$@"

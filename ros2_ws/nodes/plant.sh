#!/usr/bin/env bash
# The plant node (time master). Extra arguments are ROS arguments: -p duration_s:=2.0
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
# RIG_PLANT_PARAMS: the plant's parameter files, ':'-separated and layered (a scenario's overlays)
mapfile -t PLANT_PARAMS_ARGS < <(params_args "${RIG_PLANT_PARAMS:-$CONFIG/plant.yaml}")
run_node ev_plant plant_node ev_plant.plant_node "${PLANT_PARAMS_ARGS[@]}" "$@"

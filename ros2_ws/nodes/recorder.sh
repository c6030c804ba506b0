#!/usr/bin/env bash
# The recorder node. Extra arguments are ROS arguments: -p bag:=out/run.mcap
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_rig recorder_node ev_rig.graph.recorder_node "$@"

#!/usr/bin/env bash
# Replay a bag: replay.sh -p bag:=out/run.mcap [-p rate:=1.0] [-p await_topic:=/topic]
source "$(dirname "${BASH_SOURCE[0]}")/_common.sh"
run_node ev_rig replay_node ev_rig.graph.replay_node "$@"

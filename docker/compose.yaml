# The rig's ROS graph, one service per node, all from the image of docker/Dockerfile.
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit --exit-code-from plant
# Every service shares the host's network and IPC namespaces: DDS discovery is localhost-only
# (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, set by scripts/env.sh) and Fast DDS uses shared
# memory between processes on one host, so the containers must see one loopback and one /dev/shm.
# The bag and its analysis land in ./out on the host. Not run on the project's machines (no
# Docker engine there): kept simple and checked by reading.
x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: ev-drive-sil-rig
  network_mode: host
  ipc: host
  environment:
    ROS_DOMAIN_ID: "${ROS_DOMAIN_ID:-42}"
  volumes:
    - ../out:/rig/out

services:
  recorder:
    <<: *node
    command: ["bash", "ros2_ws/nodes/recorder.sh", "-p", "bag:=out/graph.mcap",
              "-p", "duration_s:=20.0"]
  driver:
    <<: *node
    command: ["bash", "ros2_ws/nodes/driver.sh"]
  differential:
    <<: *node
    command: ["bash", "ros2_ws/nodes/differential.sh"]
  inverter_controller_left:
    <<: *node
    command: ["bash", "ros2_ws/nodes/inverter_controller.sh", "left"]
  inverter_controller_right:
    <<: *node
    command: ["bash", "ros2_ws/nodes/inverter_controller.sh", "right"]
  plant:
    <<: *node
    # the time master: it waits for every other node before its first step, and the run ends
    # when it exits (--exit-code-from plant stops the others, the recorder closes the bag)
    command: ["bash", "ros2_ws/nodes/plant.sh", "-p", "duration_s:=20.0"]
    depends_on: [recorder, driver, differential, inverter_controller_left,
                 inverter_controller_right]

"""ev_rig: the rig put together.

Scenarios (route or cycle, mechanics mode, controllers, parameter files), the composed runner
that calls the plant, controller and driver components in the schedule of the ROS graph within
one process, the analysis of recorded bags, the studies and sweeps, and the published results;
ROS-free but for the graph's own nodes (``recorder_node``, ``replay_node``, ``live``) and the
launcher, which import rclpy. It sits above ev_plant, ev_controllers and ev_driver, which
depend only on ev_common.
"""
__version__ = '0.1.0'

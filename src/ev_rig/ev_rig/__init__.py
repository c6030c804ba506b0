"""ev_rig: the rig put together, by role.

- ``compose``: scenarios and the composed runner (one process, the graph's schedule);
- ``graph``: the ROS graph's launcher and the rig's own nodes (recorder, replay, live view);
- ``analysis``: a recorded bag's data, metrics, energy and plots;
- ``studies``: the sweep engine and the studies built on it;
- ``results`` (the published tables in docs/results), ``cli`` (the shared command-line
  vocabulary), ``testing`` (the SIL testing API and its pytest fixture).

The commands are ``python -m ev_rig.<command>``: run, graph, analyze, sweep, compare, wltp,
vmsc, train, results. Only the node modules of ``graph`` import rclpy (ev_common.ros is their
helper). ev_rig sits above ev_plant, ev_controllers and ev_driver, which depend only on
ev_common.
"""
__version__ = '0.1.0'

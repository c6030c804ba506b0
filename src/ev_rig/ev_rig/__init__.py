"""ev_rig: the rig put together (ROS-free core).

Scenarios (route or cycle, mechanics mode, controllers, parameter files), the composed runner
that calls the plant, controller and driver components in the schedule of the ROS graph within
one process, and the analysis of recorded bags. It sits above ev_plant, ev_controllers and
ev_driver, which depend only on ev_common.
"""
__version__ = '0.1.0'

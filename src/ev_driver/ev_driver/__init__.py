"""ev_driver: the driver of the EV drive SIL rig (ROS-free core plus a thin node).

The paper's 20 s route and 1 Hz drive cycles (WLTC, NEDC, UDDS, HWFET) as speed (with its rate
over each vehicle period), steering and road references; ``driver_node`` imports rclpy, the
rest does not.
"""
__version__ = '0.1.0'

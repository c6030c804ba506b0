"""ev_driver: the driver of the EV drive SIL rig (ROS-free core plus a thin node).

Planned content (issues 3, 6): the paper's 20 s route and 1 Hz drive cycles (WLTC, NEDC, UDDS,
HWFET) as speed, steering and road references.
"""
__version__ = '0.1.0'

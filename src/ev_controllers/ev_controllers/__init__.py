"""ev_controllers: controllers of the EV drive SIL rig (ROS-free cores plus thin nodes).

The electronic differential, the speed controllers (PI, fuzzy, neural), the flux estimators,
the DTC / DTFC / DTNC switching laws with variable master-slave control and the flux strategy;
the laws follow the switching-law contract of :mod:`ev_common.switching`. The node modules
(``*_node.py``) import rclpy; the rest does not.
"""
__version__ = '0.1.0'

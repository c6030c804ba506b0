"""ev_common: what the rig's packages share (ROS-free but for :mod:`ev_common.ros`, the
helpers of the node modules, which imports rclpy).

- :mod:`ev_common.jit`: the one compilation setting of every compiled kernel and law.
- :mod:`ev_common.config`: strict loading of frozen dataclasses from ROS 2 parameter files.
- :mod:`ev_common.switching`: the inverter's voltage vectors and the switching-law contract
  between a controller and the plant kernel that hosts its law (measurement layout, law state).
- :mod:`ev_common.topics`: the topic contract of the ROS graph (one table, one module).
- :mod:`ev_common.cdr`, :mod:`ev_common.bag`: CDR encoding of the contract's messages and MCAP
  recording/reading (profile ros2, cdr, ros2msg schemas).

It exists so that controllers, driver and plant depend on a contract, not on each other.
"""
__version__ = '0.1.0'

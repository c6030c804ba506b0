"""Composition: a scenario (route or cycle, mechanics, controllers, parameter files) resolved
into what one run needs (``scenario``), and the composed runner (``runner``, ``python -m
ev_rig.run``) that steps the plant, the controllers and the driver in the ROS graph's schedule
within one process, through one compiled tick (``tick``). Imports no rclpy."""

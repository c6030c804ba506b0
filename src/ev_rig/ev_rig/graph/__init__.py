"""The ROS graph: the launcher (``launcher``, ``python -m ev_rig.graph``) that starts every
node of the rig as its own process, and the rig's own nodes: the MCAP recorder
(``recorder_node``), the bag replay (``replay_node``) and the Foxglove live view (``live``).
The node modules import rclpy; the launcher and the live view do not."""

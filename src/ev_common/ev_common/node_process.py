"""The contract between a node process and the launcher that starts it, without ROS: the exit
codes, the line that carries a node's exit status in its log, and the parameter that tells it
when the run ends. ev_common.ros (the nodes' helpers) and the launcher both use it, so the
launcher stays free of rclpy."""

#: Exit codes of a node process. EXIT_STOPPED: stopped by a signal before the run's end (a
#: node that knows the run's end: the plant, and a launched graph's other nodes).
EXIT_OK, EXIT_CONFIG, EXIT_FAULT, EXIT_STOPPED = 0, 2, 3, 4
#: The line a node writes to its log (stderr) with its exit status once its work is done,
#: before it tears ROS down: what the launcher reports if the teardown crashes.
EXIT_STATUS_MARK = 'exit status: '
#: The parameter through which the launcher tells a node when the run ends.
RUN_END_PARAM = 'run_end_s'

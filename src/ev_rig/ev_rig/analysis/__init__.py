"""Analysis of a recorded run, from its bag only: the data types (``data``: RunData,
RunMetrics), the metrics (``metrics``: load_run, analyze, report), the energy breakdown and
GTR 15 band (``energy``), the plots (``plots``), and the command that reports a bag
(``report``, ``python -m ev_rig.analyze``). Imports no rclpy."""

"""``python -m ev_rig.graph``: the ROS graph launcher (ev_rig.graph.launcher)."""
import sys

from ev_rig.graph.launcher import main

sys.exit(main())

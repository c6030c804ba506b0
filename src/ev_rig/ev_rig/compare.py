"""``python -m ev_rig.compare``: the paper's Table 3 grid of torque and speed controllers.

The command of ev_rig.studies.compare.
"""
import sys

from ev_rig.studies.compare import main

if __name__ == '__main__':
    sys.exit(main())

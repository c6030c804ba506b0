"""``python -m ev_rig.vmsc``: the master-strategy study on the unequal-motor scenarios.

The command of ev_rig.studies.vmsc.
"""
import sys

from ev_rig.studies.vmsc import main

if __name__ == '__main__':
    sys.exit(main())

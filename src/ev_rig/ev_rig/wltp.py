"""``python -m ev_rig.wltp``: the WLTP cycle per control strategy: GTR 15 tolerance, energy.

The command of ev_rig.studies.wltp.
"""
import sys

from ev_rig.studies.wltp import main

if __name__ == '__main__':
    sys.exit(main())

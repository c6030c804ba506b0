"""``python -m ev_rig.train``: the neural controllers' training from recorded runs.

The command of ev_rig.studies.train.
"""
import sys

from ev_rig.studies.train import main

if __name__ == '__main__':
    sys.exit(main())

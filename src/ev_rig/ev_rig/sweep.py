"""``python -m ev_rig.sweep``: many scenarios from one sweep file, on Dask workers.

The command of ev_rig.studies.sweep.
"""
import sys

from ev_rig.studies.sweep import main

if __name__ == '__main__':
    sys.exit(main())

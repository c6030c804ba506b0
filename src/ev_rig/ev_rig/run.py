"""``python -m ev_rig.run``: the composed runner: one scenario in one process, recorded to MCAP.

The command of ev_rig.compose.run.
"""
import sys

from ev_rig.compose.run import main

if __name__ == '__main__':
    sys.exit(main())

"""``python -m ev_rig.analyze``: a recorded bag's metrics, report and plots.

The command of ev_rig.analysis.report.
"""
import sys

from ev_rig.analysis.report import main

if __name__ == '__main__':
    sys.exit(main())

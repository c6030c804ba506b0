"""The studies a sweep can report as (a sweep file's ``report:``), by name: each a
:class:`ev_rig.studies.sweep.Report` whose row a worker computes from the run's analysis and
whose tables and plots the sweep writes beside its own."""
from __future__ import annotations

from ev_rig.studies import compare, vmsc, wltp
from ev_rig.studies.sweep import Report

REPORTS: dict[str, Report] = {'compare': compare.REPORT, 'wltp': wltp.REPORT,
                              'vmsc': vmsc.REPORT}

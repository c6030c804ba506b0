"""Command line of the analysis: ``python -m ev_rig.analyze BAG [--no-plots]
[--accept-incomplete] [--salvage]``.

Prints the metrics summary of a recorded run, writes ``<bag>.metrics.json`` and PNG plots
``<bag stem>_*.png`` next to the bag. Everything is computed from the bag. ``--salvage`` first
recovers every complete record of a damaged or ``.partial`` bag into ``<stem>.salvaged.mcap``
(ev_common.salvage), says how much and up to which time, and analyses that.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ev_common.bag import BagError
from ev_rig.analysis.data import RunMetrics
from ev_rig.analysis.metrics import analyze_stream, detail_data, report

#: Runs longer than this (simulated s) say how far the analysis has got.
PROGRESS_AFTER_S = 300.0


def analyze_and_report(path: str | Path, plots: bool = True,
                       accept_incomplete: bool = False) -> RunMetrics:
    """Analyse the bag at ``path`` segment by segment, in bounded memory whatever the run's
    length (ev_rig.analysis.metrics.analyze_stream): print the report, write
    ``<bag>.metrics.json`` and, with ``plots``, the plots ``<bag stem>_*.png`` beside it;
    returns the metrics."""
    shown = [0.0]

    def progress(t_s: float) -> None:
        if t_s - shown[0] >= PROGRESS_AFTER_S:
            shown[0] = t_s
            print(f'  analysed {t_s:.0f} s of the run', file=sys.stderr, flush=True)
    metrics, data = analyze_stream(path, accept_incomplete, overview=plots, progress=progress)
    print(report(metrics))
    path = Path(path)
    json_path = path.with_suffix('.metrics.json')
    json_path.write_text(metrics.to_json())
    print(f'\nmetrics: {json_path}')
    if plots:
        from ev_rig.analysis.plots import write_plots
        detail = detail_data(path, data.detail_window_s, accept_incomplete=accept_incomplete)
        files = write_plots(metrics, data, path.with_suffix(''), detail)
        print(f'plots: {", ".join(str(f) for f in files)}')
    return metrics


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.analyze', description=__doc__)
    ap.add_argument('bag', help='an MCAP bag recorded by the rig')
    ap.add_argument('--no-plots', action='store_true')
    ap.add_argument('--accept-incomplete', action='store_true',
                    help='analyse a bag whose recording is marked incomplete (a failed run), '
                         'saying what is missing')
    ap.add_argument('--salvage', action='store_true',
                    help='recover what a crash or a cut copy left (a truncated or .partial '
                         'bag) into <stem>.salvaged.mcap and analyse it')
    ap.add_argument('--publish', metavar='DOC[/BLOCK]',
                    help='also write the run\'s headline table into docs/results/DOC.md '
                         '(ev_rig.results)')
    args = ap.parse_args(argv)
    try:
        if args.publish:
            from ev_rig.results import check_name
            check_name(args.publish)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        bag, accept = args.bag, args.accept_incomplete
        if args.salvage:
            from ev_common.salvage import salvage
            salvaged = salvage(args.bag)
            print(salvaged.summary())
            for topic, (n, last_s) in salvaged.topics.items():
                print(f'  {topic}: {n} messages, the last at {last_s:.6f} s')
            bag, accept = salvaged.output, True
        metrics = analyze_and_report(bag, plots=not args.no_plots, accept_incomplete=accept)
        if args.publish:
            import dataclasses

            from ev_rig.results import command_line, publish
            page = publish(args.publish, 'run', dataclasses.asdict(metrics),
                           command_line('python -m ev_rig.analyze', argv))
            print(f'published {args.publish} in {page}')
    except BagError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Paced graph runs with and without each real-time measure (ev_common.realtime): the lateness
figures cyclictest would report, per measure, interleaved.

Each round runs the paper route paced (``--seconds``, default its whole 20 s) through the ROS
graph once per configuration, in turn: none of the measures, each one alone (SCHED_FIFO
priority for the lockstep chain, the CPU affinity, the locked memory), and all three (what
``--real-time`` does); the next round in the reverse order, so that the machine's drifts fall
on all alike. Per configuration it prints the median over the rounds of the ticks' lateness
(p50, p99, p99.9, max, ms; ev_common.pacing) and of the overruns (ticks that started more than
0.2 ms late, and their share), and what the system refused. No assertion.

    .venv/bin/python benchmarks/realtime_benchmark.py [--seconds 20] [--rounds 2]
        [--route paper_route] [--configs none priority ...] [--publish benchmarks/realtime]

A run longer than the paper route takes another route: ``--route wltc_class3b --seconds 60
--configs priority`` is the issue's 60 s soak of what ``--real-time`` turns on.
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

from ev_common.realtime import RealTimeMeasures, probe

CONFIGS = {
    'none': RealTimeMeasures.none(),
    'priority': RealTimeMeasures(),
    'affinity': RealTimeMeasures(priority=0, affinity=True),
    'lock_memory': RealTimeMeasures(priority=0, lock_memory=True),
    'all': RealTimeMeasures.every(),
}
FIGURES = ('p50_ms', 'p99_ms', 'p999_ms', 'max_ms')


def paced_run(seconds: float, tmp: Path, tag: str, measures: RealTimeMeasures,
              route: str = 'paper_route') -> dict:
    """The plant's pacing figures (ev_common.pacing.Pacer.figures) of one paced graph run."""
    from ev_rig.graph.launcher import PACING_REPORT, run_graph
    logs = tmp / f'{tag}_logs'
    codes = run_graph(route, None, seconds, tmp / f'{tag}.mcap', logs, real_time=True,
                      measures=measures)
    if codes.get('plant') != 0:
        raise SystemExit(f'{tag}: the paced run failed: exit codes {codes}; logs in {logs}')
    return json.loads((logs / PACING_REPORT).read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=20.0, help='simulated (= wall) s per run')
    ap.add_argument('--rounds', type=int, default=2, help='rounds of every configuration')
    ap.add_argument('--route', default='paper_route', help='route or cycle (default paper_route)')
    ap.add_argument('--configs', nargs='+', choices=list(CONFIGS), default=list(CONFIGS),
                    help='the configurations to run (default: all)')
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the figures into docs/results (ev_rig.results)')
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error('--rounds must be at least 1')
    refused = {k: v for k, v in probe(RealTimeMeasures.every()).items() if v}
    from ev_rig.results import machine
    print(f'host: {machine()}; refused by the system: '
          f'{refused or "none"}', flush=True)
    got: dict[str, list[dict]] = {name: [] for name in args.configs}
    with tempfile.TemporaryDirectory(prefix='rt-bench-') as tmp:
        for k in range(args.rounds):
            order = list(got) if k % 2 == 0 else list(reversed(got))
            for name in order:
                f = paced_run(args.seconds, Path(tmp), f'{name}{k}', CONFIGS[name], args.route)
                got[name].append(f)
                print(f'round {k + 1}/{args.rounds} {name}: ' + ', '.join(
                    f'{x} {f[x]:.3f}' for x in FIGURES) + f', overruns {f["overruns"]} of '
                    f'{f["ticks"]}', flush=True)
    print(f'\n{args.route} paced, {args.seconds:g} s per run, median of {args.rounds} '
          'interleaved rounds; lateness in ms (deadline to state out); overrun: > 0.2 ms late')
    print(f'{"measures":12s} {"p50":>7s} {"p99":>7s} {"p99.9":>7s} {"max":>8s} '
          f'{"overruns":>9s} {"share":>7s}')
    rows = []
    for name, runs in got.items():
        med = {x: statistics.median(r[x] for r in runs) for x in FIGURES}
        over = statistics.median(r['overruns'] for r in runs)
        ticks = statistics.median(r['ticks'] for r in runs)
        print(f'{name:12s} {med["p50_ms"]:7.3f} {med["p99_ms"]:7.3f} {med["p999_ms"]:7.3f} '
              f'{med["max_ms"]:8.3f} {over:9.0f} {over / ticks * 100:6.2f}%')
        rows.append([name, *(f'{med[x]:.3f}' for x in FIGURES),
                     f'{over:.0f} of {ticks:.0f} ({over / ticks * 100:.2f} %)'])
    if args.publish:
        from ev_rig.results import command_line, publish
        caption = (f'{args.route} paced through the ROS graph ({args.seconds:g} s per run, '
                   f'median of {args.rounds} interleaved rounds): each tick\'s lateness from '
                   'its deadline to its state going out (ms), and the overruns (more than '
                   f'0.2 ms late); refused by the system: {refused or "none"}')
        page = publish(args.publish, 'table', {
            'caption': caption,
            'columns': ['measures', 'p50', 'p99', 'p99.9', 'max', 'overruns'], 'rows': rows},
            command_line('python benchmarks/realtime_benchmark.py', None), title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

"""ROS-graph benchmark: the paper route through the real node processes, against the composed
runner.

Runs, in one session on this machine:

- tick exchange mode, ``--seconds`` of the paper route through ev_rig.graph (six processes:
  driver, differential, two inverter controllers, plant, recorder), ``--repeats`` times: the
  real-time factor of the plant's stepping loop (median), from the plant's own timing;
- the composed runner on the same window, as many times (median);
- a per-node table: CPU per tick, messages published and taken per tick and peak memory, from
  the line every node prints at exit (ev_common.ros.NodeStats). A node's CPU includes its start
  (imports, discovery, compilation), so the per-tick figures are the difference between the
  long runs and one run of ``--short-seconds``, divided by the difference in ticks;
- the paced mode (``--real-time``) on the same window: the factor it holds, its overruns and
  its ticks' lateness (p50, p99, p99.9, max);
- switching exchange mode on ``--switching-seconds``.

No assertion: it prints figures.

    .venv/bin/python benchmarks/graph_benchmark.py [--seconds 20] [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import re
import statistics
import tempfile
import time
from pathlib import Path


def graph_run(seconds: float, tmp: Path, tag: str, **kw) -> tuple[int, float, dict, float]:
    """(ticks, stepping wall s, node stats, whole-run wall s) of one graph run."""
    from ev_rig.graph.launcher import node_stats, run_graph, stepping_time
    logs = tmp / f'{tag}_logs'
    t0 = time.monotonic()
    codes = run_graph('paper_route', None, seconds, tmp / f'{tag}.mcap', logs, **kw)
    total = time.monotonic() - t0
    ticks, loop_s = stepping_time(codes, logs)
    return ticks, loop_s, node_stats(logs), total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=20.0,
                    help='simulated s per run (default the whole paper route)')
    ap.add_argument('--short-seconds', type=float, default=1.0,
                    help='the run whose node CPU is taken off (start-up cost)')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--switching-seconds', type=float, default=0.5,
                    help='window for the switching exchange mode (0: skip)')
    ap.add_argument('--no-paced', action='store_true', help='skip the paced (--real-time) run')
    ap.add_argument('--record-direct', action='store_true',
                    help='the recorder on the loop\'s topics instead of the plant\'s relay')
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the figures into docs/results (ev_rig.results)')
    args = ap.parse_args()
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    from ev_rig.graph.launcher import PACING_REPORT

    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        relay = {'relay': not args.record_direct}
        long_runs = [graph_run(args.seconds, tmp, f'tick{i}', **relay)
                     for i in range(args.repeats)]
        short = graph_run(args.short_seconds, tmp, 'short', **relay)
        composed = [run(resolve(Scenario(duration_s=args.seconds)), tmp / f'c{i}.mcap',
                        progress=False).wall_time_s for i in range(args.repeats)]
        paced = None if args.no_paced else graph_run(args.seconds, tmp, 'paced',
                                                     real_time=True, **relay)
        sw = None
        if args.switching_seconds > 0:
            sw = graph_run(args.switching_seconds, tmp, 'switching', exchange='switching',
                           **relay)
        paced_log = '' if paced is None else (tmp / 'paced_logs' / 'plant.log').read_text()
        report = tmp / 'paced_logs' / PACING_REPORT
        figures = json.loads(report.read_text()) if report.is_file() else None

    ticks = long_runs[0][0]
    loops = [r[1] for r in long_runs]
    loop_s = statistics.median(loops)
    how = 'on the loop\'s topics' if args.record_direct else 'through the plant\'s relay'
    print(f'ROS graph, tick mode, paper route {args.seconds:g} s ({ticks} ticks of 1 ms), six '
          f'processes on this machine, the recorder {how}, median of {args.repeats}')
    print(f'  stepping loop      {loop_s:8.2f} s   {args.seconds / loop_s:6.2f}x real time   '
          f'(runs: {", ".join(f"{args.seconds / x:.2f}x" for x in loops)})')
    print(f'  per lockstep tick  {loop_s / ticks * 1e3:8.3f} ms')
    print(f'  whole run          {statistics.median(r[3] for r in long_runs):8.2f} s   '
          '(process start, discovery, compile, stop)')
    c = statistics.median(composed)
    print(f'  composed runner    {c:8.2f} s   {args.seconds / c:6.2f}x real time; graph '
          f'overhead {(loop_s - c) / ticks * 1e3:.3f} ms per tick')
    d_ticks = ticks - short[0]
    print(f'\nper node, per tick (runs of {args.seconds:g} s minus one of '
          f'{args.short_seconds:g} s: {d_ticks} ticks)')
    print(f'  {"node":28s} {"CPU us":>8s} {"published":>10s} {"taken":>8s} {"peak MB":>8s}')
    totals = [0.0, 0.0, 0.0]
    node_rows = []
    from ev_rig.graph.launcher import NODE_LOGS
    for name in NODE_LOGS:
        longs = [r[2][name] for r in long_runs if name in r[2]]
        if not longs or name not in short[2]:
            print(f'  {name:28s} (no stats line in its log)')
            continue
        cpu = (statistics.median(x[0] for x in longs) - short[2][name][0]) / d_ticks * 1e6
        pub = (longs[0][2] - short[2][name][2]) / d_ticks
        take = (longs[0][3] - short[2][name][3]) / d_ticks
        rss = max(x[1] for x in longs)
        totals = [totals[0] + cpu, totals[1] + pub, totals[2] + take]
        print(f'  {name:28s} {cpu:8.0f} {pub:10.2f} {take:8.2f} {rss:8.0f}')
        node_rows.append([name, f'{cpu:.0f}', f'{pub:.2f}', f'{take:.2f}', f'{rss:.0f}'])
    print(f'  {"all nodes":28s} {totals[0]:8.0f} {totals[1]:10.2f} {totals[2]:8.2f}')
    node_rows.append(['all nodes', f'{totals[0]:.0f}', f'{totals[1]:.2f}', f'{totals[2]:.2f}',
                      ''])
    lines = [['tick mode, stepping loop', f'{args.seconds / loop_s:.2f}x real time (runs '
              f'{", ".join(f"{args.seconds / x:.2f}x" for x in loops)}), '
              f'{loop_s / ticks * 1e3:.3f} ms per tick'],
             ['composed runner, same window', f'{args.seconds / c:.2f}x real time']]
    if paced is not None:
        m = re.search(r'paced at real time: (\d+) of (\d+) ticks overran', paced_log)
        overruns = f'{m.group(1)} of {m.group(2)} ticks overran' if m else 'no pacing summary'
        if figures is not None:
            overruns += (f'; lateness p50 {figures["p50_ms"]:.3f} ms, p99 '
                         f'{figures["p99_ms"]:.3f} ms, p99.9 {figures["p999_ms"]:.3f} ms, max '
                         f'{figures["max_ms"]:.3f} ms')
        print(f'\npaced mode (--real-time), {args.seconds:g} s: stepping loop {paced[1]:.2f} s '
              f'({args.seconds / paced[1]:.3f}x real time), {overruns}')
        lines.append(['paced mode (--real-time)', f'{args.seconds / paced[1]:.3f}x real time, '
                      f'{overruns}'])
    if sw is not None:
        n_periods = sw[0] * 20
        print(f'\nswitching exchange mode, {args.switching_seconds:g} s window ({n_periods} '
              f'exchanges of 50 us periods): stepping loop {sw[1]:.2f} s, '
              f'{sw[1] / n_periods * 1e3:.3f} ms per exchange (target: a 0.5 s window in '
              '<= 15 s)')
        lines.append([f'switching exchange mode, {args.switching_seconds:g} s window',
                      f'{sw[1]:.2f} s, {sw[1] / n_periods * 1e3:.3f} ms per exchange'])
    print('\ntargets: tick mode >= 2x real time (median of 3, the whole paper route: '
          '--seconds 20); paced mode 1.0x, at most 0.1 % of the ticks late by more than '
          '0.2 ms, p99 lateness <= 0.2 ms')
    if args.publish:
        from ev_rig.results import command_line, publish
        command = command_line('python benchmarks/graph_benchmark.py', None)
        caption = (f'The ROS graph on the paper route ({args.seconds:g} s, six node processes, '
                   f'median of {args.repeats})')
        publish(args.publish, 'table', {'caption': caption, 'columns': ['what', 'figure'],
                                        'rows': lines}, command, title='benchmarks')
        page = publish(args.publish + '_nodes', 'table', {
            'caption': f'Per node and tick (runs of {args.seconds:g} s less one of '
                       f'{args.short_seconds:g} s, so start-up is taken off)',
            'columns': ['node', 'CPU (us)', 'published', 'taken', 'peak memory (MB)'],
            'rows': node_rows}, command, title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

"""WLTP benchmark: WLTC class 3b in vehicle mode with switching-level DTC at Ts 50 us.

1. The composed runner on the whole cycle (1800 s) in a fresh process, recording profile
   ``windows`` (the default for long runs): wall time, real-time factor, compile time, bag size
   and the process's peak memory; then the analysis of that bag (wall time, peak memory).
2. Bag size per recording profile, measured on a ``--profile-seconds`` slice of the cycle and
   given per simulated second and scaled to the 1800 s cycle.
3. The ROS graph (tick exchange mode, six processes) on a ``--graph-seconds`` slice of the
   cycle in vehicle mode: its real-time factor against the composed runner's.

Targets: composed runner <= 3 min for the cycle (goal 90 s). Prints; no assertion.

    .venv/bin/python benchmarks/wltp_benchmark.py [--graph-seconds 60] [--skip-graph]
                                                  [--publish DOC/BLOCK]
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CYCLE = 'wltc_class3b'
CYCLE_S = 1800.0


_PEAK = ('import resource, runpy, sys\n'
         'module, sys.argv = sys.argv[1], sys.argv[1:]\n'
         'try:\n'
         '    runpy.run_module(module, run_name="__main__")\n'
         'except SystemExit as exc:\n'
         '    if exc.code not in (0, None):\n'
         '        raise\n'
         'print("PEAK_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n')


def _child(module: str, args: list[str]) -> tuple[float, float, str]:
    """(wall s, peak RSS MB, stdout) of ``python -m module args`` in a fresh process."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-c', _PEAK, module, *args], capture_output=True,
                          text=True)
    wall = time.monotonic() - t0
    if proc.returncode != 0:
        raise SystemExit(f'{module} {" ".join(args)} failed:\n{proc.stderr[-2000:]}')
    peak = re.search(r'PEAK_KB (\d+)', proc.stdout)
    return wall, int(peak.group(1)) / 1e3, proc.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    # long enough that the idle first 11 s (all zeros, compressing to nothing) weigh little
    ap.add_argument('--profile-seconds', type=float, default=120.0)
    ap.add_argument('--graph-seconds', type=float, default=60.0)
    ap.add_argument('--skip-graph', action='store_true')
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the figures into docs/results (ev_rig.results)')
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bag = tmp / 'wltc.mcap'
        wall, rss_run, out = _child('ev_rig.run', ['--route', CYCLE, '--mechanics', 'vehicle',
                                                   '--out', str(bag), '--quiet'])
        m = re.search(r'simulated in ([\d.]+) s \(([\d.]+)x real time, after ([\d.]+) s', out)
        loop_s, rtf, compile_s = (float(g) for g in m.groups())
        size_mb = bag.stat().st_size / 1e6
        a_wall, rss_an, _ = _child('ev_rig.analyze', [str(bag)])
        bag.unlink()
        sizes = {}
        for profile in ('full', 'windows', 'ticks'):
            p = tmp / f'{profile}.mcap'
            windows = ['--sample-window', f'0:{args.profile_seconds / 60:g}'] \
                if profile == 'windows' else []
            _child('ev_rig.run', ['--route', CYCLE, '--mechanics', 'vehicle', '--duration',
                                  str(args.profile_seconds), '--record', profile, *windows,
                                  '--out', str(p), '--quiet'])
            sizes[profile] = p.stat().st_size / 1e6 / args.profile_seconds
            p.unlink()
        graph = None
        if not args.skip_graph:
            from ev_rig.graph.launcher import run_graph, stepping_time
            codes = run_graph(CYCLE, 'vehicle', args.graph_seconds, tmp / 'g.mcap',
                              tmp / 'logs', recording='ticks')
            graph = stepping_time(codes, tmp / 'logs')
    print(f'composed runner, {CYCLE} ({CYCLE_S:.0f} s) in vehicle mode, DTC + PI, Ts 50 us, '
          'recording windows (1 s of samples every 60 s)')
    print(f'  tick loop        {loop_s:8.1f} s   {rtf:5.1f}x real time   (target <= 180 s, '
          'goal 90 s)')
    print(f'  whole process    {wall:8.1f} s   (start, compile {compile_s:.1f} s, loop, close)')
    print(f'  peak memory      {rss_run:8.0f} MB   bag {size_mb:.0f} MB')
    print(f'  analysis         {a_wall:8.1f} s   peak memory {rss_an:.0f} MB')
    print(f'bag size per recording profile (measured on {args.profile_seconds:g} s, windows '
          'at 1 s per 60 s)')
    for profile, mb_per_s in sizes.items():
        print(f'  {profile:8s} {mb_per_s:6.2f} MB per simulated second  ~{mb_per_s * CYCLE_S:7.0f}'
              f' MB for the cycle')
    rows = [['composed runner, tick loop', f'{loop_s:.1f} s, {rtf:.1f}x real time'],
            ['composed runner, whole process', f'{wall:.1f} s (compile {compile_s:.1f} s)'],
            ['composed runner, peak memory', f'{rss_run:.0f} MB'],
            ['bag (profile windows)', f'{size_mb:.0f} MB'],
            ['analysis of the bag', f'{a_wall:.1f} s, peak memory {rss_an:.0f} MB'],
            *([f'bag size, profile {p}', f'{mb:.2f} MB per simulated second'] for p, mb in
              sizes.items())]
    if graph is not None:
        ticks, g_loop = graph
        print(f'ROS graph, tick mode, first {args.graph_seconds:g} s of {CYCLE} in vehicle mode '
              f'({ticks} ticks): {args.graph_seconds / g_loop:.2f}x real time '
              f'({g_loop / ticks * 1e3:.3f} ms per tick); the whole cycle would take '
              f'~{CYCLE_S / (args.graph_seconds / g_loop) / 60:.0f} min')
        rows.append([f'ROS graph, first {args.graph_seconds:g} s',
                     f'{args.graph_seconds / g_loop:.2f}x real time '
                     f'({g_loop / ticks * 1e3:.3f} ms per tick)'])
    if args.publish:
        from ev_rig.results import command_line, publish
        page = publish(args.publish, 'table', {
            'caption': f'{CYCLE} ({CYCLE_S:.0f} s) in vehicle mode, DTC + PI, Ts 50 us, the '
                       'composed runner with recording profile windows (1 s of samples every '
                       '60 s)', 'columns': ['what', 'figure'], 'rows': rows},
            command_line('python benchmarks/wltp_benchmark.py', None), title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

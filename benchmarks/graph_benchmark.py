"""ROS-graph benchmark (tick exchange mode): the paper route through the real node processes.

Runs ``--seconds`` of the paper route through ev_rig.graph in tick mode and
``--switching-seconds`` in switching mode (six processes: driver,
differential, two inverter controllers, plant, recorder), reads the plant's own timing of its
stepping loop from its log, and runs the composed runner on the same window for comparison.
Prints the real-time factor, the wall time per lockstep exchange (one control tick) and the
overhead against the composed runner. No assertion.

    .venv/bin/python benchmarks/graph_benchmark.py [--seconds 2]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=2.0)
    ap.add_argument('--switching-seconds', type=float, default=0.5,
                    help='window for the switching exchange mode (0: skip)')
    args = ap.parse_args()
    from ev_rig.graph import run_graph, stepping_time
    from ev_rig.runner import run
    from ev_rig.scenario import Scenario, resolve

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        codes = run_graph('paper_route', None, args.seconds, Path(tmp) / 'g.mcap',
                          Path(tmp) / 'logs')
        total = time.monotonic() - t0
        ticks, loop_s = stepping_time(codes, Path(tmp) / 'logs')
        composed = run(resolve(Scenario(duration_s=args.seconds)), Path(tmp) / 'c.mcap',
                       progress=False)
        sw = None
        if args.switching_seconds > 0:
            codes = run_graph('paper_route', None, args.switching_seconds, Path(tmp) / 's.mcap',
                              Path(tmp) / 'slogs', exchange='switching')
            sw = stepping_time(codes, Path(tmp) / 'slogs')
    print(f'ROS graph, tick mode, paper route {args.seconds:g} s ({ticks} ticks of 1 ms), '
          'six processes on this machine')
    print(f'  stepping loop      {loop_s:8.2f} s   {args.seconds / loop_s:6.2f}x real time')
    print(f'  per lockstep tick  {loop_s / ticks * 1e3:8.3f} ms')
    print(f'  whole run          {total:8.2f} s   (process start, discovery, compile, stop)')
    print(f'  composed runner    {composed.wall_time_s:8.2f} s   '
          f'{composed.real_time_factor:6.2f}x real time; graph overhead '
          f'{(loop_s - composed.wall_time_s) / ticks * 1e3:.3f} ms per tick')
    if sw is not None:
        n_periods = sw[0] * 20
        print(f'switching exchange mode, {args.switching_seconds:g} s window ({n_periods} '
              f'exchanges of 50 us periods)')
        print(f'  stepping loop      {sw[1]:8.2f} s   {sw[1] / n_periods * 1e3:.3f} ms per '
              'exchange   (target: a 0.5 s window in <= 15 s)')
    print('target (tick mode) >= 1.5x real time')


if __name__ == '__main__':
    main()

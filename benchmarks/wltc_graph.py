"""The whole WLTC class 3b through the ROS graph, as a new user runs it, against the composed
runner on the same scenario.

    .venv/bin/python benchmarks/wltc_graph.py [--duration 1800] [--out out/wltc_graph]

Runs ``run_graph.sh --route wltc_class3b --mechanics vehicle --record windows`` (every node its
own process), then the composed runner on the same scenario, and prints: the graph's wall
time and real-time factor, per node CPU, peak memory and messages (the line each node prints
at exit), the recorder's verdict, both bags' sizes, and whether every topic of the graph's bag
holds exactly the composed runner's messages (ev_common.bag.topic_digests; the graph may also
have answered the plant's final output, inputs stamped t_N, which the runner never asks).
Exit code 1 if the run failed or the bags differ. No timing assertion.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=None,
                    help='simulated seconds (default: the whole cycle, 1800 s)')
    ap.add_argument('--out', type=Path, default=Path('out/wltc_graph'))
    args = ap.parse_args()
    from ev_common.bag import read_metadata, recording_problems, topic_digests
    from ev_common.topics import TOPICS
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    from ev_rig.graph.launcher import NODE_LOGS, node_stats, run_graph, stepping_time

    args.out.mkdir(parents=True, exist_ok=True)
    graph_bag, logs = args.out / 'graph.mcap', args.out / 'graph.logs'
    t0 = time.monotonic()
    codes = run_graph('wltc_class3b', 'vehicle', args.duration, graph_bag, logs,
                      recording='windows')
    wall = time.monotonic() - t0
    print(f'graph: exit codes {codes}, whole run {wall:.0f} s')
    if any(codes.values()):
        print((logs / 'plant.log').read_text()[-2000:], file=sys.stderr)
        return 1
    ticks, loop_s = stepping_time(codes, logs)
    r = resolve(Scenario(route='wltc_class3b', mechanics='vehicle', duration_s=args.duration,
                         recording='windows'))
    print(f'  {ticks} ticks ({r.duration_s:g} s) stepped in {loop_s:.0f} s: '
          f'{r.duration_s / loop_s:.2f}x real time')
    verdict = [line for line in (logs / 'recorder.log').read_text().splitlines()
               if line.startswith('recorder:')]
    print('  ' + (verdict[-1] if verdict else 'no recorder verdict in its log'))
    print(f'  recording marked complete: {not recording_problems(read_metadata(graph_bag))}')
    stats = node_stats(logs)
    print('\n| node | CPU (s) | CPU per tick (us) | peak memory (MB) | published | taken |')
    print('|---|---|---|---|---|---|')
    for name in NODE_LOGS:
        if name in stats:
            cpu, rss, pub, take = stats[name]
            print(f'| {name} | {cpu:.0f} | {cpu / ticks * 1e6:.0f} | {rss:.0f} | {pub} | '
                  f'{take} |')
    composed_bag = args.out / 'composed.mcap'
    c = run(r, composed_bag, progress=False)
    print(f'\ncomposed runner: {c.wall_time_s:.0f} s ({c.real_time_factor:.1f}x real time)')
    print(f'bag sizes: graph {graph_bag.stat().st_size / 1e6:.0f} MB, composed '
          f'{composed_bag.stat().st_size / 1e6:.0f} MB')
    t_end = r.n_ticks * int(round(r.plant.sim.tc_s * 1e9))
    # the graph may answer the final output (inputs stamped t_N)
    inputs = {t.name: t_end for t in TOPICS if t.schedule.endswith('_input')}
    g, k = topic_digests(graph_bag, inputs), topic_digests(composed_bag)
    same = g == k
    for topic in sorted(set(g) | set(k)):
        mark = 'equal' if g.get(topic) == k.get(topic) else 'DIFFERENT'
        print(f'  {topic:40s} {g.get(topic, (0, ""))[0]:>9d} messages  {mark}')
    print(f'graph bag == composed bag, topic by topic: {same}')
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())

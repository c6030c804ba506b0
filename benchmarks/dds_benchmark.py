"""DDS options benchmark: what the transport, the recorder's history and the message sizes
change in the ROS graph's unpaced tick mode on the paper route, the options interleaved
round by round (median of ``--repeats``), each against the defaults in the same session.

Options (each alone, the rest at the rig's defaults):

- ``defaults``: Fast DDS's builtin transports (shared memory and UDPv4), the recorder keeping
  every message (reliable, transient local, keep all) and reading the loop's messages from the
  plant's relay (/plant/exchange, once per vehicle period), recording profile ``full``;
- ``record_direct``: the recorder subscribes to the loop's topics itself (three more takes per
  tick, and one more reader of each loop message);
- ``shm_only``: ros2_ws/config/dds/shm_only.xml (shared memory the only transport);
- ``udp_loopback``: ros2_ws/config/dds/udp_loopback.xml (UDPv4 on 127.0.0.1 only);
- ``recorder_depth_100``: the recorder's subscriptions keep the last 100 messages per topic;
- ``no_samples``: recording profile ``ticks`` (no /plant/samples: the 58 kB message of each
  vehicle period, 200 switching periods x 36 fields, is not published).

Each round runs every option once, the order rotated by one from round to round, so that
neither the machine's drifts nor a run's place in the round favour one. Printed per option: the
stepping loop's real-time factor (median and runs), the median of its rounds' ratios to the
defaults, and the CPU all nodes spent per tick more than the defaults' in the same round (the
whole runs' CPU, from each node's exit line: start-up is the same for every option and drops
out of the difference), with the recorder's takes per tick. No assertion.

    .venv/bin/python benchmarks/dds_benchmark.py [--seconds 5] [--repeats 3]
                                                 [--publish DOC/BLOCK]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from graph_benchmark import graph_run  # noqa: E402

DDS = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'config' / 'dds'
OPTIONS = {
    'defaults': {},
    'record_direct': {'relay': False},
    'shm_only': {'dds_profile': DDS / 'shm_only.xml'},
    'udp_loopback': {'dds_profile': DDS / 'udp_loopback.xml'},
    'recorder_depth_100': {'recorder_history_depth': 100},
    'no_samples': {'recording': 'ticks'},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--options', nargs='+', default=list(OPTIONS), choices=list(OPTIONS))
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the figures into docs/results (ev_rig.results)')
    args = ap.parse_args()
    options = ['defaults'] + [o for o in args.options if o != 'defaults']
    rtf: dict[str, list[float]] = {o: [] for o in options}
    #: per option and round: all nodes' CPU s, ticks, the recorder's takes
    cost: dict[str, list[tuple[float, int, int]]] = {o: [] for o in options}
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        for k in range(args.repeats):
            for option in options[k % len(options):] + options[:k % len(options)]:
                ticks, loop_s, stats, _total = graph_run(args.seconds, tmp, f'{option}{k}',
                                                         **OPTIONS[option])
                rtf[option].append(args.seconds / loop_s)
                cost[option].append((sum(v[0] for v in stats.values()), ticks,
                                     stats.get('recorder', (0, 0, 0, 0))[3]))
                print(f'round {k + 1}: {option:20s} {rtf[option][-1]:5.2f}x real time',
                      flush=True)
    rows = []
    print(f'ROS graph, tick mode, paper route {args.seconds:g} s, median of {args.repeats} '
          'interleaved rounds')
    for option in options:
        med = statistics.median(rtf[option])
        # the ratio of each round's pair, then the median: the rounds share the machine's load
        ratio = statistics.median(x / y for x, y in zip(rtf[option], rtf['defaults']))
        runs = ', '.join(f'{x:.2f}x' for x in rtf[option])
        extra_us = statistics.median((c[0] - d[0]) / c[1] * 1e6
                                     for c, d in zip(cost[option], cost['defaults']))
        takes = statistics.median(c[2] / c[1] for c in cost[option])
        print(f'  {option:20s} {med:5.2f}x ({runs})  {ratio:5.2f} of the defaults, '
              f'{extra_us:+5.0f} us of CPU per tick, recorder {takes:.2f} takes per tick')
        rows.append([option, f'{med:.2f}x ({runs})', f'{ratio:.2f}', f'{extra_us:+.0f}',
                     f'{takes:.2f}'])
    if args.publish:
        from ev_rig.results import command_line, publish
        page = publish(args.publish, 'table', {
            'caption': f'DDS options in the graph\'s tick mode, paper route {args.seconds:g} s '
                       f'(six node processes), each alone against the defaults, interleaved, '
                       f'median of {args.repeats}',
            'columns': ['option', 'stepping loop (runs)', 'ratio to the defaults (median of '
                        'the rounds\' ratios)', 'CPU per tick against the defaults (us, all '
                        'nodes)', 'recorder takes per tick'],
            'rows': rows},
            command_line('python benchmarks/dds_benchmark.py', None), title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

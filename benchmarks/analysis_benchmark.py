"""Analysis benchmark: the memory and time of analysing long bags, segment by segment
(``python -m ev_rig.analyze``, ev_rig.analysis.metrics.analyze_stream) against the whole run in
memory (ev_rig.analysis.metrics.analyze), each in a fresh process.

The bags are real runs of the composed runner in vehicle mechanics with recording profile
``windows`` (the default for long runs): WLTC class 3b (1800 s) and the shipped three
back-to-back cycles ``wltc_class3b_x3`` (5400 s). The streaming analysis' peak memory should
not grow with the run (target: at most 2 GB whatever its length); the whole-run analysis'
grows with it. Prints; no assertion.

    .venv/bin/python benchmarks/analysis_benchmark.py [--cycles wltc_class3b wltc_class3b_x3]
                                                      [--whole wltc_class3b]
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from wltp_benchmark import _child  # noqa: E402

_WHOLE = ('import resource, sys\n'
          'from ev_rig.analysis.metrics import analyze\n'
          'analyze(sys.argv[1])\n'
          'print("PEAK_KB", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n')


def _whole(bag: Path) -> tuple[float, float]:
    """(wall s, peak RSS MB) of the whole-run analysis of ``bag`` in a fresh process."""
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-c', _WHOLE, str(bag)], capture_output=True,
                          text=True)
    wall = time.monotonic() - t0
    if proc.returncode != 0:
        raise SystemExit(f'whole-run analysis of {bag} failed:\n{proc.stderr[-2000:]}')
    return wall, int(re.search(r'PEAK_KB (\d+)', proc.stdout).group(1)) / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--cycles', nargs='+', default=['wltc_class3b', 'wltc_class3b_x3'])
    ap.add_argument('--whole', nargs='*', default=['wltc_class3b'],
                    help='the cycles also analysed whole in memory (the x3 cycle needs ~14 GB)')
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the figures into docs/results (ev_rig.results)')
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for cycle in args.cycles:
            bag = Path(tmp) / f'{cycle}.mcap'
            print(f'{cycle}: running the composed runner ...', flush=True)
            _child('ev_rig.run', ['--route', cycle, '--mechanics', 'vehicle', '--out',
                                  str(bag), '--quiet'])
            size_mb = bag.stat().st_size / 1e6
            s_wall, s_peak, out = _child('ev_rig.analyze', [str(bag)])
            duration = float(re.search(r', ([\d.]+) s, distance', out).group(1))
            whole = _whole(bag) if cycle in args.whole else None
            rows.append([cycle, f'{duration:.0f}', f'{size_mb:.0f}', f'{s_wall:.1f}',
                         f'{s_peak:.0f}', f'{whole[0]:.1f}' if whole else 'not run',
                         f'{whole[1]:.0f}' if whole else 'not run'])
            print(f'  {duration:.0f} s simulated, bag {size_mb:.0f} MB; streaming analysis '
                  f'(report, metrics, plots) {s_wall:.1f} s, peak {s_peak:.0f} MB'
                  + (f'; whole run in memory (metrics) {whole[0]:.1f} s, peak {whole[1]:.0f}'
                     ' MB' if whole else ''), flush=True)
            bag.unlink()
    columns = ['cycle', 'simulated (s)', 'bag (MB)', 'streaming analysis (s)',
               'streaming peak (MB)', 'whole run in memory (s)', 'whole-run peak (MB)']
    print(' | '.join(columns))
    for r in rows:
        print(' | '.join(r))
    if args.publish:
        from ev_rig.results import command_line, publish
        page = publish(args.publish, 'table', {
            'caption': 'the analysis of long bags (composed runner, vehicle mechanics, DTC + '
                       'PI, recording profile windows), each in a fresh process: '
                       '`python -m ev_rig.analyze` (segment by segment, with the report, '
                       'metrics JSON and plots) against the metrics of the whole run in '
                       'memory', 'columns': columns, 'rows': rows},
            command_line('python benchmarks/analysis_benchmark.py', None), title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

"""Sweep throughput: the same 8 runs of the paper route (the 3 x 3 grid's first 8 cells, 20 s
each, motor_only) serially in one process and on a local Dask cluster of 2 worker processes.

    python benchmarks/sweep_throughput.py [--duration 20] [--runs 8] [--repeat 3]

Prints the serial times, the cluster's start-up, the cluster's times for the runs (started and
compiled workers), and the median speed-up. The serial runs share the machine with the idle
workers. The figures are this machine's (2 cores); no test asserts on them.
"""
from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from pathlib import Path

import yaml


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=20.0)
    ap.add_argument('--runs', type=int, default=8)
    ap.add_argument('--repeat', type=int, default=3,
                    help='serial and cluster timings, interleaved (this machine varies by '
                         '~10 %% from one to the next): the median speed-up is reported')
    args = ap.parse_args()
    from ev_rig.studies.sweep import load_sweep, prewarm, run_one, start_client
    pairs = list(itertools.product(('dtc', 'dtfc', 'dtnc'), ('pi', 'fl', 'ann')))[:args.runs]
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / 'bench.yaml'
        f.write_text(yaml.safe_dump({
            'name': 'throughput', 'base': {'route': 'paper_route', 'mechanics': 'motor_only',
                                           'duration_s': args.duration, 'recording': 'ticks'},
            'runs': [{'torque_controller': t, 'speed_controller': s} for t, s in pairs]}))
        sweep = load_sweep(f)
        jobs = list(zip(sweep.runs, sweep.keys))
        # both sides compiled first: the serial process here, the workers at their start-up
        warm_serial = prewarm(sweep.controllers)
        t0 = time.perf_counter()
        client, cluster = start_client(2, None)
        client.run(prewarm, sweep.controllers)
        startup = time.perf_counter() - t0
        serial, parallel = [], []
        try:
            for rep in range(args.repeat):
                t0 = time.perf_counter()
                for spec, key in jobs:
                    assert run_one(spec, str(Path(d) / f'serial{rep}'), key)['error'] is None
                serial.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                futures = [client.submit(run_one, spec, str(Path(d) / f'dask{rep}'), key,
                                         pure=False) for spec, key in jobs]
                assert all(fu.result()['error'] is None for fu in futures)
                parallel.append(time.perf_counter() - t0)
        finally:
            client.close()
            cluster.close()
    ratios = sorted(s / p for s, p in zip(serial, parallel))
    print(f'{len(jobs)} runs of {args.duration:g} s of the paper route (motor_only), '
          f'{args.repeat} times:')
    print(f'  serial, one process:        {" ".join(f"{t:5.1f}" for t in serial)} s (after '
          f'{warm_serial:.1f} s of compilation)')
    print(f'  local Dask, 2 workers:      {" ".join(f"{t:5.1f}" for t in parallel)} s '
          f'(start-up, compilation included, {startup:.1f} s more, once)')
    print(f'  speed-up:                   {ratios[len(ratios) // 2]:7.2f}x median '
          f'[{ratios[0]:.2f} - {ratios[-1]:.2f}]; '
          f'{sum(serial) / (sum(parallel) + startup):.2f}x with the start-up')


if __name__ == '__main__':
    main()

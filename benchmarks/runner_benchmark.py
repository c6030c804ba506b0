"""Composed-runner benchmark: real-time factor on the paper route with switching-level DTC at
the configured Ts (ros2_ws/config/plant.yaml), both mechanics modes, recording included; then
each torque controller (DTC, DTFC, DTNC with the PI speed loop) in motor_only, with its cost
against conventional DTC (the fuzzy and neural laws should stay within 2x).

Each mode runs in a fresh process: the kernel is compiled first (timed separately), then the
route runs 3 times with a vehicle period per compiled call (ev_rig.compose.tick, the default) and 3
times with a tick per call (what a paced run or a live view does), interleaved; the table gives
the median, min and max real-time factor of each (this shared 2-core machine varies by ~20 %
run to run), the cost per tick, and for comparison the kernel alone (the same two DTC laws, no
driver, controllers or recording).
Prints; no assertion.

    .venv/bin/python benchmarks/runner_benchmark.py [--seconds 20] [--publish DOC/BLOCK]

``--publish`` also writes the table into docs/results/DOC.md (ev_rig.results).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def child(mode: str, seconds: float, torque: str = 'dtc') -> dict:
    from ev_controllers.inverter_controller import make_law
    from ev_plant.plant import Plant, RoadInput
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve

    r = resolve(Scenario(mechanics=mode, duration_s=seconds, torque_controller=torque,
                         speed_controller='pi'))
    walls, py_walls, compile_s, size = [], [], 0.0, 0

    def each_tick(k: int) -> None:      # a tick per call, as a paced run is called
        pass
    with tempfile.TemporaryDirectory() as tmp:
        run(r, Path(tmp) / 'warm.mcap', progress=False, on_tick=each_tick)   # warms the writer
        for rep in range(3):
            res = run(r, Path(tmp) / f'{rep}.mcap', progress=False)
            walls.append(res.wall_time_s)
            compile_s = compile_s or res.compile_s
            size = res.bag_path.stat().st_size
            py_walls.append(run(r, Path(tmp) / f'py{rep}.mcap', progress=False,
                                on_tick=each_tick).wall_time_s)
    plant = Plant(r.plant)
    laws = [make_law(r.controller, r.plant.sim.ts_s) for _ in range(2)]
    road = RoadInput.flat(r.plant.tyre)
    plant.advance(*laws, road)
    n = int(round(seconds / r.plant.sim.tc_s))
    t0 = time.perf_counter()
    for _ in range(n):
        plant.advance(*laws, road)
    kernel = time.perf_counter() - t0
    walls.sort()
    py_walls.sort()
    return {'mode': mode, 'torque': torque, 'sim_s': seconds, 'rtf': seconds / walls[1],
            'python_rtf': seconds / py_walls[1], 'python_rtf_min': seconds / py_walls[-1],
            'python_rtf_max': seconds / py_walls[0],
            'rtf_min': seconds / walls[-1], 'rtf_max': seconds / walls[0],
            'us_per_tick': walls[1] / n * 1e6, 'kernel_rtf': seconds / kernel,
            'kernel_us_per_tick': kernel / n * 1e6, 'compile_s': compile_s,
            'bag_mb': size / 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--child', help=argparse.SUPPRESS)
    ap.add_argument('--torque', default='dtc', help=argparse.SUPPRESS)
    ap.add_argument('--publish', metavar='DOC/BLOCK',
                    help='also write the table into docs/results (ev_rig.results)')
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.seconds, args.torque)))
        return
    rows = []
    for mode, torque in (('motor_only', 'dtc'), ('vehicle', 'dtc'), ('motor_only', 'dtfc'),
                         ('motor_only', 'dtnc')):
        out = subprocess.run([sys.executable, __file__, '--child', mode, '--seconds',
                              str(args.seconds), '--torque', torque], check=True,
                             capture_output=True, text=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f'composed runner, paper route ({args.seconds:g} s), DTC at Ts from plant.yaml, '
          'recording to MCAP (zstd); median of 3 [min - max]')
    print(f'{"mode":11s} {"law":5s} {"compiled tick":>24s} {"us/tick":>8s} '
          f'{"a tick per call":>24s} {"kernel only":>12s} {"kernel us/tick":>15s} '
          f'{"compile s":>9s} {"bag MB":>7s}')
    for r in rows:
        print(f'{r["mode"]:11s} {r["torque"]:5s} {r["rtf"]:8.1f}x '
              f'[{r["rtf_min"]:5.1f} - {r["rtf_max"]:5.1f}]x '
              f'{r["us_per_tick"]:8.1f} {r["python_rtf"]:8.1f}x '
              f'[{r["python_rtf_min"]:5.1f} - {r["python_rtf_max"]:5.1f}]x '
              f'{r["kernel_rtf"]:11.1f}x {r["kernel_us_per_tick"]:15.1f} '
              f'{r["compile_s"]:9.1f} {r["bag_mb"]:7.1f}')
    print('targets: >= 25x real time motor_only, >= 20x vehicle (a period per call)')
    base = rows[0]
    for r in rows[2:]:
        print(f'{r["torque"].upper()} costs {base["rtf"] / r["rtf"]:.2f}x the time of DTC in the '
              f'whole runner, {base["kernel_rtf"] / r["kernel_rtf"]:.2f}x in the kernel alone '
              f'(budget 2x)')
    if args.publish:
        from ev_rig.results import command_line, publish
        table = {'caption': f'The composed runner on the paper route ({args.seconds:g} s, Ts '
                            'from plant.yaml, every component, recorded to MCAP with zstd); '
                            'real-time factor, median of 3 [min - max]; the kernel alone runs '
                            'the same two laws without driver, controllers or recording.',
                 'columns': ['mode', 'law', 'a period per call', 'us per tick', 'a tick per call',
                             'kernel alone', 'kernel us per tick', 'compile (s)', 'bag (MB)'],
                 'rows': [[r['mode'], r['torque'].upper(),
                           f'{r["rtf"]:.1f}x [{r["rtf_min"]:.1f} - {r["rtf_max"]:.1f}]',
                           f'{r["us_per_tick"]:.0f}',
                           f'{r["python_rtf"]:.1f}x [{r["python_rtf_min"]:.1f} - '
                           f'{r["python_rtf_max"]:.1f}]', f'{r["kernel_rtf"]:.1f}x',
                           f'{r["kernel_us_per_tick"]:.0f}', f'{r["compile_s"]:.1f}',
                           f'{r["bag_mb"]:.0f}'] for r in rows]}
        page = publish(args.publish, 'table', table,
                       command_line('python benchmarks/runner_benchmark.py', None),
                       title='benchmarks')
        print(f'published {args.publish} in {page}')


if __name__ == '__main__':
    main()

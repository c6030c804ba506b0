"""Plant benchmark: substeps per second, real-time factor and peak memory, both mechanics modes.

The four-motor plant at the configured ts and h (ros2_ws/config/plant.yaml) runs an open-loop
V/f start (0 -> 20 Hz in 1 s, then held) one control tick per call, as the plant node will. Each
mode runs in a fresh process so its peak RSS is its own, and repeats the run 3 times: the table
gives the median (timings on this shared 2-core machine vary by ~20 % run to run) and the
spread. Prints a table; no assertion.

    .venv/bin/python benchmarks/plant_benchmark.py [--seconds 5]
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time


def child(mode: str, seconds: float) -> dict:
    from ev_plant import laws
    from ev_plant.params import load_plant_params
    from ev_plant.plant import Plant, RoadInput

    params = load_plant_params()
    params = params.with_sim(mechanics=mode)
    sim = params.sim
    road = RoadInput.flat(params.tyre)

    def start_law():
        return laws.vf_sigma_delta(0.0, 20.0, 1.0, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V, sim.ts_s)

    Plant(params).advance(start_law(), start_law(), road)  # load the compiled kernel untimed
    n_ticks = int(round(seconds / sim.tc_s))
    walls = []
    for _rep in range(3):
        plant = Plant(params)
        law, law_r = start_law(), start_law()
        t0 = time.perf_counter()
        for _ in range(n_ticks):
            plant.advance(law, law_r, road)
        walls.append(time.perf_counter() - t0)
    wall = sorted(walls)[1]
    substeps = n_ticks * sim.periods_per_tick * sim.substeps_per_period
    return {
        'mode': mode, 'sim_s': n_ticks * sim.tc_s, 'wall_s': wall,
        'rtf': n_ticks * sim.tc_s / wall, 'substeps_per_s': substeps / wall,
        'rtf_min': n_ticks * sim.tc_s / max(walls), 'rtf_max': n_ticks * sim.tc_s / min(walls),
        'us_per_period': wall / (n_ticks * sim.periods_per_tick) * 1e6,
        'ts_us': sim.ts_s * 1e6, 'h_us': sim.h_s * 1e6,
        'peak_rss_mib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=5.0, help='simulated seconds per mode')
    ap.add_argument('--child', choices=('motor_only', 'vehicle'), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.seconds)))
        return
    print(f'plant benchmark: four motors, two inverters, {args.seconds:g} s simulated per mode, '
          'one tick per call, one core')
    print(f'{"mode":<11} {"ts us":>6} {"h us":>6} {"substeps/s":>12} {"us/period":>10} '
          f'{"real-time x":>12} {"(min..max)":>12} {"peak MiB":>9}')
    for mode in ('motor_only', 'vehicle'):
        out = subprocess.run([sys.executable, __file__, '--child', mode, '--seconds',
                              str(args.seconds)], check=True, capture_output=True, text=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f'{r["mode"]:<11} {r["ts_us"]:6.1f} {r["h_us"]:6.1f} {r["substeps_per_s"]:12.3e} '
              f'{r["us_per_period"]:10.3f} {r["rtf"]:12.1f} '
              f'{r["rtf_min"]:5.1f}..{r["rtf_max"]:<5.1f} {r["peak_rss_mib"]:9.0f}')
    print('target: >= 20x real time on one core')


if __name__ == '__main__':
    main()

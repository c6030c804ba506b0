"""Convergence of the plant's integration substep h: the study behind the choice of ``h_s``.

The plant is driven by an open-loop V/f start whose vector sequence is fixed in advance (the
modulator uses a model bus voltage, not the measured one), so every h sees exactly the same
switching. The torque traces (one sample per switching period, all four motors) at h = ts / n
are compared with a reference at the finest h; the figure of merit is the largest deviation in
N m over the run.

    python -m ev_plant.convergence [--mechanics vehicle] [--duration 0.3]
"""
from __future__ import annotations

import argparse

import numpy as np

from ev_plant import laws
from ev_plant.layout import SM_TORQUE
from ev_plant.params import PlantParams, load_plant_params
from ev_plant.plant import Plant, RoadInput

#: V/f start used by the study: 0 -> 20 Hz in 0.25 s at the rated V/f ratio.
VF_END_HZ = 20.0
VF_RAMP_S = 0.25


def torque_trace(params: PlantParams, duration_s: float) -> np.ndarray:
    """Torque samples (periods x 4 motors, N m) of the study's V/f start with these params."""
    plant = Plant(params)
    sim = params.sim
    v_model = params.battery.ocv_v[-1] * 0.9
    law = laws.vf_sigma_delta(0.0, VF_END_HZ, VF_RAMP_S, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V,
                              sim.ts_s, v_model)
    n_ticks = int(round(duration_s / sim.tc_s))
    samples = plant.advance(law, law.copy(), RoadInput.flat(params.tyre), n_ticks)
    return samples.array[:, SM_TORQUE:SM_TORQUE + 4].copy()


def study(params: PlantParams, duration_s: float, divisors=(1, 2, 4, 8),
          reference_divisor: int = 32) -> dict[int, float]:
    """Max |torque(h = ts / n) - torque(h = ts / reference)| in N m, for each n in divisors."""
    ts = params.sim.ts_s
    ref = torque_trace(params.with_sim(h_s=ts / reference_divisor), duration_s)
    return {n: float(np.max(np.abs(torque_trace(params.with_sim(h_s=ts / n), duration_s) - ref)))
            for n in divisors}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--params', default=None, help='plant params file (default: ros2_ws/config)')
    ap.add_argument('--mechanics', choices=('motor_only', 'vehicle'), default=None)
    ap.add_argument('--duration', type=float, default=0.3, help='simulated seconds')
    args = ap.parse_args(argv)
    params = load_plant_params(args.params)
    if args.mechanics:
        params = params.with_sim(mechanics=args.mechanics)
    res = study(params, args.duration)
    print(f'mechanics {params.sim.mechanics}, ts {params.sim.ts_s * 1e6:.1f} us, '
          f'{args.duration} s V/f start; reference h = ts/32')
    print(f'{"h (us)":>8} {"max |dT| (N m)":>16} {"of rated":>10}')
    for n, err in res.items():
        print(f'{params.sim.ts_s / n * 1e6:8.3f} {err:16.3e} '
              f'{err / params.motor.rated_torque_n_m:10.2e}')


if __name__ == '__main__':
    main()

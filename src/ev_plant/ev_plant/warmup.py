"""Compile (or load from NUMBA_CACHE_DIR) every kernel specialisation the rig uses, once.

Run before a test session or a multi-process run so that workers and nodes find the cache warm:
    python -m ev_plant.warmup
"""
from __future__ import annotations

import time

from ev_plant import laws
from ev_plant.motor import pack_motor, sine_bench
from ev_plant.params import MECHANICS_MODES, load_plant_params
from ev_plant.plant import Plant, RoadInput


def warm_up() -> float:
    """Run every law pair in both mechanics modes for one tick; return the seconds it took."""
    t0 = time.perf_counter()
    params = load_plant_params()
    ts = params.sim.ts_s
    law_makers = (lambda: laws.vector_sequence([0]), lambda: laws.six_step(10.0),
                  lambda: laws.vf_sigma_delta(0.0, 10.0, 1.0, 6.5, 10.0, ts))
    for mode in MECHANICS_MODES:
        p = params.with_sim(mechanics=mode)
        for make in law_makers:
            Plant(p).advance(make(), make(), RoadInput.flat(p.tyre))
        Plant(p).hold_vector(RoadInput.flat(p.tyre), ts)
    sine_bench(pack_motor(params.motor, params.vehicle.wheel_radius_m), 100.0, 50.0, 0.0, False,
               1e-3, 1e-5, 1e-4)
    return time.perf_counter() - t0


def main() -> None:
    print(f'warmup: kernels ready in {warm_up():.1f} s')


if __name__ == '__main__':
    main()

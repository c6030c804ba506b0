"""Fill NUMBA_CACHE_DIR with every compiled function the rig uses that numba can cache:
the plant's (ev_plant.warmup) and the switching laws'. Run before tests or multi-process runs:
    python -m ev_rig.compose.warmup
(The kernel entry point that takes the laws is compiled per process: ev_common.jit.)
"""
from __future__ import annotations

import time

import numpy as np

from ev_common.switching import N_MEAS
from ev_controllers.inverter_controller import make_law_by_name
from ev_controllers.params import TORQUE_CONTROLLERS, load_inverter_controller_params
from ev_plant.warmup import warm_up as warm_up_plant


def warm_up() -> float:
    t0 = time.perf_counter()
    warm_up_plant()
    p = load_inverter_controller_params()
    for name in TORQUE_CONTROLLERS:
        law = make_law_by_name(name, p, 5e-5)
        law.fn(law.state, law.params, law.table, np.zeros(N_MEAS), np.zeros(3, dtype=np.int64))
    return time.perf_counter() - t0


if __name__ == '__main__':
    print(f'warmup: compiled functions ready in {warm_up():.1f} s')

"""Battery on the shared DC bus: open-circuit voltage table and series resistance.

    v_dc = OCV(SOC) - R_b i_bat,    d SOC / dt = -i_bat / (3600 C_Ah)

i_bat > 0 discharges; regeneration (i_bat < 0) charges through the same resistance. OCV is
linear between the table points and held at the end values outside them (as np.interp, which
numba makes three times slower than this loop over a dozen points). There is no
DC-link capacitor: the bus voltage follows the battery current without delay.
"""
from __future__ import annotations

import numpy as np

from ev_common.jit import jit
from ev_plant.params import BatteryParams


def pack_battery(b: BatteryParams) -> tuple[np.ndarray, np.ndarray]:
    """(SOC breakpoints, OCV values in V) as float arrays for the kernel."""
    return np.asarray(b.soc_breakpoints, dtype=np.float64), np.asarray(b.ocv_v, dtype=np.float64)


@jit
def open_circuit_voltage(soc, soc_bp, ocv_v):
    """OCV (V) at ``soc``, linear between breakpoints, clamped at the ends."""
    n = soc_bp.shape[0]
    if soc <= soc_bp[0]:
        return ocv_v[0]
    for i in range(1, n):
        if soc <= soc_bp[i]:
            w = (soc - soc_bp[i - 1]) / (soc_bp[i] - soc_bp[i - 1])
            return ocv_v[i - 1] + w * (ocv_v[i] - ocv_v[i - 1])
    return ocv_v[n - 1]

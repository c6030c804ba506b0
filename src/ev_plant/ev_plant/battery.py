"""The shared DC bus: battery (open-circuit voltage table, series resistance) and the
inverters' DC-link capacitor C across its terminals.

    i_bat = (OCV(SOC) - v_C) / R_b,   C dv_C/dt = i_bat - i_dc,l - i_dc,r,
    d SOC / dt = -i_bat / (3600 C_Ah),   v_dc = v_C

i_bat > 0 discharges; regeneration (i_bat < 0) charges through the same resistance. The
capacitor takes the inverters' switching ripple (R_b C of a few switching periods), so the
battery's resistive loss is that of the period-mean current, as in a real drive. OCV is linear
between the table points and held at the end values outside them (as np.interp, which numba
makes three times slower than this loop over a dozen points).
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

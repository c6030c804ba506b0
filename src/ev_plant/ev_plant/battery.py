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

from ev_common.jit import jit, jit_inline
from ev_plant.layout import (
    E_BATT_LOSS,
    E_CHEM,
    E_TERM_NET,
    Q_VC,
    SOC,
    V_C,
    VP_C_DC,
    VP_CAP_AS,
    VP_RB,
)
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


@jit_inline
def dc_bus_derivative(x, ocv, i_dc_l, i_dc_r, p_drawn_w, vp, dx):
    """The DC bus's share of dx/dt (module docstring), with ``p_drawn_w`` (W) drawn from the
    capacitor at constant power besides the inverters' DC currents (A): their commutation
    energy and the motors' iron loss. Integrates the battery's counters (chemical energy
    OCV i_bat, resistive loss R_b i_bat^2, terminal energy v_C i_bat) and the capacitor's
    voltage-time area. Returns the battery current i_bat (A)."""
    v_dc = x[V_C]
    i_bat = (ocv - v_dc) / vp[VP_RB]
    dx[SOC] = -i_bat / vp[VP_CAP_AS]
    dx[E_CHEM] = ocv * i_bat
    dx[E_BATT_LOSS] = vp[VP_RB] * i_bat * i_bat
    dx[E_TERM_NET] = v_dc * i_bat
    dx[V_C] = (i_bat - i_dc_l - i_dc_r - p_drawn_w / v_dc) / vp[VP_C_DC]
    dx[Q_VC] = v_dc
    return i_bat

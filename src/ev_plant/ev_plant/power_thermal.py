"""The inverters' junction temperatures (ev_plant.params.InverterThermalParams): per leg the
upper and lower IGBT and the upper and lower freewheeling diode, each on its part's Foster
network from junction to case, the leg's module through its case-to-heatsink resistance on
the inverter's heatsink, the heatsink through a resistance and a capacitance to the coolant:

    T_j,d = T_hs + R_cs P_leg + sum_k T_d,k,     tau_k dT_d,k/dt = r_k P_d - T_d,k,
    C_hs dT_hs/dt = P_inv - (T_hs - T_cool) / R_hs.

Each device's loss is what the kernel books to it (ev_plant.kernel, per period: its
conduction at the period's starting current, the share of the period it conducts, and its
commutations' switching energies): over a control tick the mean, P_d = dE_d / Tc, so the
zero-order-hold update is exact for every first-order node, T' = a T + (1 - a) r P with a =
e^(-Tc / tau) (the heatsink: T' = T_cool + a (T_hs - T_cool) + (1 - a) R_hs P_inv, a =
e^(-Tc / (R_hs C_hs))). The case node has no capacitance of its own (the module's baseplate
is in the heatsink's). The Foster stages of the data (FF200R12KE3: 12 us to 65 ms) are
resolved by the tick's 1 ms as its zero-order hold resolves them: the fastest stage follows
the tick's mean loss, not its switching-period ripple.

After each update the junction temperatures set, per device, where T_j lies among the part's
curve temperatures (TH_SEG, TH_WT), which the drops read (ev_plant.inverter.device_line).
Source of the network's form: the usual datasheet thermal model of a power module (the
Foster network of the data, junction to case; e.g. Infineon AN2008-03), with a lumped
heatsink.
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit
from ev_plant.layout import (
    DEV_TEMPS,
    E_DEV,
    E_DEV_MARK,
    FOSTER_STAGES,
    N_DEVICES,
    TH_FOSTER,
    TH_HS,
    TH_J,
    TH_LEG_DIODE,
    TH_LEG_IGBT,
    TH_SEG,
    TH_WT,
    VP_C_HS,
    VP_DEV_NT_DIODE,
    VP_DEV_NT_IGBT,
    VP_DEV_T_DIODE,
    VP_DEV_T_IGBT,
    VP_FOSTER_R_DIODE,
    VP_FOSTER_R_IGBT,
    VP_FOSTER_TAU_DIODE,
    VP_FOSTER_TAU_IGBT,
    VP_R_CS,
    VP_R_HS,
    VP_T_COOL,
    VP_TJ_COUPLED,
    VP_TJ_FIXED,
)
from ev_plant.params import InverterLossParams, InverterThermalParams

#: Device d of a leg: 0 upper IGBT, 1 lower IGBT, 2 upper diode, 3 lower diode.
UPPER_IGBT, LOWER_IGBT, UPPER_DIODE, LOWER_DIODE = range(4)


def pack_power_thermal(inv: InverterLossParams, th: InverterThermalParams,
                       p: np.ndarray) -> None:
    """The network's parameters into the vehicle vector (layout ``VP_TJ_*``, ``VP_FOSTER_*``,
    ``VP_R_CS`` ... ``VP_T_COOL``) and the curves' temperatures (``VP_DEV_NT_*``,
    ``VP_DEV_T_*``; with a part)."""
    p[VP_TJ_COUPLED] = 1.0 if th.coupled else 0.0
    p[VP_TJ_FIXED] = inv.junction_temperature_degc
    p[VP_R_HS] = th.heatsink_to_coolant_k_per_w
    p[VP_C_HS] = th.heatsink_capacitance_j_per_k
    p[VP_T_COOL] = th.coolant_temperature_degc
    if not inv.part:
        return
    from ev_plant.devices import load_part
    part = load_part(inv.part)
    for base_r, base_tau, foster in ((VP_FOSTER_R_IGBT, VP_FOSTER_TAU_IGBT, part.igbt_foster),
                                     (VP_FOSTER_R_DIODE, VP_FOSTER_TAU_DIODE,
                                      part.diode_foster)):
        if len(foster) > FOSTER_STAGES:
            raise ValueError(f'{inv.part}: a Foster network of {len(foster)} stages; the plant '
                             f'takes at most {FOSTER_STAGES}')
        for k, (r, tau) in enumerate(foster):
            p[base_r + k], p[base_tau + k] = r, tau
        for k in range(len(foster), FOSTER_STAGES):
            p[base_r + k], p[base_tau + k] = 0.0, 1.0
    p[VP_R_CS] = part.r_th_cs_k_per_w
    for base_n, base_t, curves in ((VP_DEV_NT_IGBT, VP_DEV_T_IGBT, part.igbt_channel),
                                   (VP_DEV_NT_DIODE, VP_DEV_T_DIODE, part.diode_channel)):
        if len(curves) > DEV_TEMPS:
            raise ValueError(f'{inv.part}: curves at {len(curves)} temperatures; the plant '
                             f'takes at most {DEV_TEMPS}')
        p[base_n] = len(curves)
        for k, c in enumerate(curves):
            p[base_t + k] = c.t_j_degc


@jit
def set_segments(x, vp):
    """Per device, the segment of its part's curve temperatures that its T_j lies in and the
    weight within it (TH_SEG, TH_WT: the drop is (1 - w) v_seg + w v_seg+1), continued
    linearly beyond the outer temperatures; one curve: segment 0, weight 0."""
    for k in range(N_DEVICES):
        diode = (k % 4) >= 2
        n = int(vp[VP_DEV_NT_DIODE] if diode else vp[VP_DEV_NT_IGBT])
        base = VP_DEV_T_DIODE if diode else VP_DEV_T_IGBT
        if n < 2:
            x[TH_SEG + k] = 0.0
            x[TH_WT + k] = 0.0
            continue
        t = x[TH_J + k]
        seg = 0
        while seg < n - 2 and t > vp[base + seg + 1]:
            seg += 1
        t0, t1 = vp[base + seg], vp[base + seg + 1]
        x[TH_SEG + k] = seg
        x[TH_WT + k] = (t - t0) / (t1 - t0)


@jit
def init_power_thermal(x, vp):
    """The network at rest at the coolant's temperature (coupled), or every junction at the
    fixed temperature; the legs' summaries and the drops' segments to match."""
    t0 = vp[VP_T_COOL] if vp[VP_TJ_COUPLED] > 0.0 else vp[VP_TJ_FIXED]
    for k in range(N_DEVICES):
        x[TH_J + k] = t0
        x[E_DEV + k] = 0.0
        x[E_DEV_MARK + k] = 0.0
        for s in range(FOSTER_STAGES):
            x[TH_FOSTER + FOSTER_STAGES * k + s] = 0.0
    for inv in range(2):
        x[TH_HS + inv] = vp[VP_T_COOL] if vp[VP_TJ_COUPLED] > 0.0 else t0
    leg_summaries(x)
    set_segments(x, vp)


@jit
def leg_summaries(x):
    """Each leg's hotter IGBT and hotter diode (TH_LEG_IGBT, TH_LEG_DIODE)."""
    for leg in range(6):
        b = TH_J + 4 * leg
        x[TH_LEG_IGBT + leg] = max(x[b + UPPER_IGBT], x[b + LOWER_IGBT])
        x[TH_LEG_DIODE + leg] = max(x[b + UPPER_DIODE], x[b + LOWER_DIODE])


@jit
def power_thermal_tick(x, vp, tc):
    """Advance the network by the control tick of ``tc`` (s) that just ended (module
    docstring), with each device's mean loss over it; then the legs' summaries and the drops'
    segments. Without coupling it only moves the marks."""
    if vp[VP_TJ_COUPLED] == 0.0:
        for k in range(N_DEVICES):
            x[E_DEV_MARK + k] = x[E_DEV + k]
        return
    r_cs = vp[VP_R_CS]
    a_hs = math.exp(-tc / (vp[VP_R_HS] * vp[VP_C_HS]))
    t_cool = vp[VP_T_COOL]
    for inv in range(2):
        p_inv = 0.0
        for k in range(12 * inv, 12 * inv + 12):
            p_inv += x[E_DEV + k] - x[E_DEV_MARK + k]
        p_inv /= tc
        x[TH_HS + inv] = t_cool + a_hs * (x[TH_HS + inv] - t_cool) \
            + (1.0 - a_hs) * vp[VP_R_HS] * p_inv
    # the Foster stages stage by stage, so that each stage's decay over the tick is computed
    # once for the IGBTs and once for the diodes, not once per device; each junction's rise
    # over its case accumulates in T_j, in the stages' order
    for s in range(FOSTER_STAGES):
        a_igbt = math.exp(-tc / vp[VP_FOSTER_TAU_IGBT + s])
        a_diode = math.exp(-tc / vp[VP_FOSTER_TAU_DIODE + s])
        for k in range(N_DEVICES):
            diode = k % 4 >= 2
            a = a_diode if diode else a_igbt
            r = vp[(VP_FOSTER_R_DIODE if diode else VP_FOSTER_R_IGBT) + s]
            p = (x[E_DEV + k] - x[E_DEV_MARK + k]) / tc
            slot = TH_FOSTER + FOSTER_STAGES * k + s
            x[slot] = a * x[slot] + (1.0 - a) * r * p
            x[TH_J + k] = (0.0 if s == 0 else x[TH_J + k]) + x[slot]
    for inv in range(2):
        for leg in range(3):
            b = 12 * inv + 4 * leg
            p_leg = 0.0
            for d in range(4):
                p_leg += x[E_DEV + b + d] - x[E_DEV_MARK + b + d]
            t_case = x[TH_HS + inv] + r_cs * p_leg / tc
            for d in range(4):
                x[TH_J + b + d] = t_case + x[TH_J + b + d]
    for k in range(N_DEVICES):
        x[E_DEV_MARK + k] = x[E_DEV + k]
    leg_summaries(x)
    set_segments(x, vp)

"""Two-level voltage-source inverter feeding two motors in parallel (one side of the car).

Switching state (S_a, S_b, S_c), S = 1: upper switch on. With an isolated star point the phase
voltages are v_aN = V_dc (2 S_a - S_b - S_c) / 3 (and cyclic), so in amplitude-invariant
alpha-beta:  v_alpha = V_dc (2 S_a - S_b - S_c) / 3,  v_beta = V_dc (S_b - S_c) / sqrt(3).
Both motors of a side see the same voltage vector. DC current:
i_dc = sum over the two motors of (S_a i_a + S_b i_b + S_c i_c); with i_a + i_b + i_c = 0 this
makes V_dc i_dc equal the motors' input power 1.5 (v . i) exactly for ideal switches; with
the devices' conduction drops (:func:`lossy_alpha_beta_voltage`) the difference is the
conduction loss, and each commutation costs a switching energy (:func:`commutation_energy`).

Vector numbering (Takahashi): V0 = 000, V1 = 100, V2 = 110, V3 = 010, V4 = 011, V5 = 001,
V6 = 101, V7 = 111; V1..V6 point at 0, 60, ..., 300 degrees.
"""
from __future__ import annotations

import math

from ev_common.jit import jit, jit_inline
from ev_common.switching import (  # noqa: F401  (re-exported: the plant's inverter model)
    SQRT3,
    VECTOR_SWITCHES,
    alpha_beta_voltage,
    blanking_error,
    vector_index,
    vector_voltage,
)
from ev_plant.layout import (
    N_GRID,
    VP_DEV_DIODE,
    VP_DEV_EOFF,
    VP_DEV_EON,
    VP_DEV_ERR,
    VP_DEV_IGBT,
    VP_DEV_ITOP,
    VP_DEV_VTEST,
    VP_INV_CURVES,
    VP_INV_EOFF,
    VP_INV_EON,
    VP_INV_EREC,
    VP_INV_IREF,
    VP_INV_ON,
    VP_INV_RCE,
    VP_INV_RF,
    VP_INV_VCE0,
    VP_INV_VF0,
    VP_INV_VREF,
)


@jit
def phase_currents(i_alpha, i_beta):
    """(i_a, i_b, i_c) from alpha-beta currents (inverse Clarke, amplitude invariant)."""
    return (i_alpha, -0.5 * i_alpha + 0.5 * SQRT3 * i_beta, -0.5 * i_alpha - 0.5 * SQRT3 * i_beta)


@jit
def dc_current(sa, sb, sc, i_alpha_1, i_beta_1, i_alpha_2, i_beta_2):
    """DC-side current (A) of an inverter feeding two motors."""
    a1, b1, c1 = phase_currents(i_alpha_1, i_beta_1)
    a2, b2, c2 = phase_currents(i_alpha_2, i_beta_2)
    return sa * (a1 + a2) + sb * (b1 + b2) + sc * (c1 + c2)


@jit_inline
def grid_value(vp, base, a):
    """A datasheet curve on the kernel's current grid (layout ``VP_DEV_*``: i_k = I_top (k /
    (N - 1))^2) at current ``a`` >= 0 (A): the interval from sqrt(a / I_top) (N - 1), then
    linear in current within it, continued with the last segment beyond I_top."""
    top = vp[VP_DEV_ITOP]
    n1 = N_GRID - 1.0
    k = int(math.sqrt(a / top) * n1)
    if k > N_GRID - 2:
        k = N_GRID - 2
    i0 = top * (k / n1) ** 2
    i1 = top * ((k + 1) / n1) ** 2
    f = (a - i0) / (i1 - i0)
    return vp[base + k] + f * (vp[base + k + 1] - vp[base + k])


@jit_inline
def igbt_drop(a, vp):
    """v_CE (V) of a conducting IGBT at current ``a`` >= 0 (A): the part's output
    characteristic (``vp[VP_INV_CURVES]``), or the hand values V_CE0 + r_CE a."""
    if vp[VP_INV_CURVES] > 0.0:
        return grid_value(vp, VP_DEV_IGBT, a)
    return vp[VP_INV_VCE0] + vp[VP_INV_RCE] * a


@jit_inline
def diode_drop(a, vp):
    """v_F (V) of a conducting freewheeling diode at current ``a`` >= 0 (A): the part's
    curve, or the hand values V_F0 + r_F a."""
    if vp[VP_INV_CURVES] > 0.0:
        return grid_value(vp, VP_DEV_DIODE, a)
    return vp[VP_INV_VF0] + vp[VP_INV_RF] * a


@jit
def device_drop(s, i, vp):
    """Forward drop (V, >= 0) of the device of a leg that conducts current ``i`` (A, > 0 out
    of the leg into the motor) in switch state ``s`` (1: upper switch on): the upper IGBT
    (s = 1, i > 0) or the lower one (s = 0, i < 0), :func:`igbt_drop`; otherwise the
    freewheeling diode that carries it, :func:`diode_drop`. No current, no drop."""
    if i == 0.0:
        return 0.0
    a = abs(i)
    if (s == 1) == (i > 0.0):
        return igbt_drop(a, vp)
    return diode_drop(a, vp)


@jit
def lossy_alpha_beta_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, vp):
    """(v_alpha, v_beta, conduction loss W) of a leg set with its devices' drops.

    Each leg's pole voltage (to the DC link's negative rail) is s V_dc less the drop in the
    direction of its current: v_k0 = s_k V_dc - sign(i_k) v_dev,k; with an isolated star point
    the motor sees v_alpha = (2 v_a0 - v_b0 - v_c0) / 3, v_beta = (v_b0 - v_c0) / sqrt(3). The
    DC link still delivers V_dc sum s_k i_k, so the motor's input falls short of it by exactly
    sum v_dev,k |i_k|: the conduction loss (sum i_k = 0 removes the star point's voltage)."""
    ia, ib, ic = phase_currents(i_alpha, i_beta)
    da = device_drop(sa, ia, vp)
    db = device_drop(sb, ib, vp)
    dc = device_drop(sc, ic, vp)
    va = sa * v_dc - math.copysign(da, ia)
    vb = sb * v_dc - math.copysign(db, ib)
    vc = sc * v_dc - math.copysign(dc, ic)
    loss = da * abs(ia) + db * abs(ib) + dc * abs(ic)
    return (2.0 * va - vb - vc) / 3.0, (vb - vc) / SQRT3, loss


@jit
def commutation_energy(s_old, s_new, i, v_dc, vp):
    """Switching energy (J) of one leg's change of state with current ``i`` (A, > 0 out of the
    leg): a rise with i > 0 or a fall with i < 0 moves the current from a diode to an IGBT
    (E_on of the IGBT + E_rec of the diode), the other two from an IGBT to a diode (E_off).
    A part's curves (``vp[VP_INV_CURVES]``): E(|i|) at the test voltage, times V_dc / V_test;
    the hand values: scaled linearly from the reference point, E_ref |i| / I_ref V_dc / V_ref."""
    if s_old == s_new or i == 0.0:
        return 0.0
    to_igbt = (s_new == 1) == (i > 0.0)
    a = abs(i)
    if vp[VP_INV_CURVES] > 0.0:
        if to_igbt:
            e = grid_value(vp, VP_DEV_EON, a) + grid_value(vp, VP_DEV_ERR, a)
        else:
            e = grid_value(vp, VP_DEV_EOFF, a)
        return e * v_dc / vp[VP_DEV_VTEST]
    e_ref = vp[VP_INV_EON] + vp[VP_INV_EREC] if to_igbt else vp[VP_INV_EOFF]
    return e_ref * a / vp[VP_INV_IREF] * v_dc / vp[VP_INV_VREF]


@jit_inline
def inverter_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, vp):
    """(v_alpha, v_beta, conduction loss W) that one inverter applies in state (S_a, S_b, S_c)
    to the motors whose summed alpha-beta current (A) is (i_alpha, i_beta): ideal switches
    (:func:`alpha_beta_voltage`, no loss), or the devices' drops of
    :func:`lossy_alpha_beta_voltage` where the loss model is on (``vp[VP_INV_ON]``)."""
    if vp[VP_INV_ON] > 0.0:
        return lossy_alpha_beta_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, vp)
    v_alpha, v_beta = alpha_beta_voltage(sa, sb, sc, v_dc)
    return v_alpha, v_beta, 0.0


@jit_inline
def blanked_leg(s, i, e, v_dc, vp):
    """(pole voltage V, DC current A, conduction loss W) of one leg in state ``s`` with
    current ``i`` (A, > 0 out of the leg) over a period whose blanking error is ``e``
    (:func:`blanking_error`): its effective state s_eff = s + e, its mean voltage s_eff V_dc
    less the mean drop in the current's direction, (1 - |e|) v_dev(s, i) + |e| v_F(i) where the
    blanking put the current through the diode (:func:`device_drop`), and the DC current
    s_eff i. The kernel's step is the period, so the blanking enters as its volt-seconds, not
    its timing within the period."""
    drop = device_drop(s, i, vp)
    if e != 0.0 and i != 0.0:
        b = abs(e)
        drop = (1.0 - b) * drop + b * diode_drop(abs(i), vp)
    s_eff = s + e
    return s_eff * v_dc - math.copysign(drop, i), s_eff * i, drop * abs(i)


@jit_inline
def blanked_inverter(sa, sb, sc, ea, eb, ec, v_dc, i_alpha, i_beta, vp):
    """(v_alpha, v_beta, conduction loss W, DC current A) of one inverter with its legs'
    blanking errors (ea, eb, ec) in the present period (:func:`blanked_leg`), for the summed
    alpha-beta current (A) of its motors; the devices' drops where the loss model is on
    (``vp[VP_INV_ON]``; without it every hand value is 0 and no part is set, so the drops are
    0). i_dc = sum s_eff,k i_k: with i_a + i_b + i_c = 0 the DC link delivers the motors'
    input plus the conduction loss exactly."""
    ia, ib, ic = phase_currents(i_alpha, i_beta)
    va, ia_dc, la = blanked_leg(sa, ia, ea, v_dc, vp)
    vb, ib_dc, lb = blanked_leg(sb, ib, eb, v_dc, vp)
    vc, ic_dc, lc = blanked_leg(sc, ic, ec, v_dc, vp)
    return ((2.0 * va - vb - vc) / 3.0, (vb - vc) / SQRT3, la + lb + lc,
            ia_dc + ib_dc + ic_dc)

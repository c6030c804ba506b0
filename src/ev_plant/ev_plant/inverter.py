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
    E_DEV,
    N_GRID,
    TH_SEG,
    TH_WT,
    VP_DEV_DIODE,
    VP_DEV_EOFF,
    VP_DEV_EON,
    VP_DEV_ERR,
    VP_DEV_GRID_I,
    VP_DEV_GRID_INV,
    VP_DEV_IGBT,
    VP_DEV_INV_ITOP,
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
    VP_PROT_BAND,
    WK_D,
    WK_LEG,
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
def grid_interval(vp, a):
    """Where current ``a`` >= 0 (A) lies on the kernel's current grid (layout ``VP_DEV_*``:
    i_k = I_top (k / (N - 1))^2): (k, f) with k = floor(sqrt(a / I_top) (N - 1)), the last
    interval beyond I_top, and f = (a - i_k) / (i_k+1 - i_k) (> 1 beyond I_top). The grid's
    points and inverse widths are tables of ``vp`` (VP_DEV_GRID_I, VP_DEV_GRID_INV), so that
    a lookup costs one square root and no division."""
    k = int(math.sqrt(a * vp[VP_DEV_INV_ITOP]) * (N_GRID - 1.0))
    if k > N_GRID - 2:
        k = N_GRID - 2
    return k, (a - vp[VP_DEV_GRID_I + k]) * vp[VP_DEV_GRID_INV + k]


@jit_inline
def grid_line(vp, base, w, k, f):
    """(v, dv/di in units per A) of two adjacent datasheet curves (the second N_GRID after the
    first) blended (1 - w) v_0 + w v_1, on grid interval k at fraction f
    (:func:`grid_interval`): linear in current within the interval."""
    b0 = base + k
    d0 = vp[b0 + 1] - vp[b0]
    if w == 0.0:
        # one curve: the next block may be the end of vp, so it is not read
        return vp[b0] + f * d0, d0 * vp[VP_DEV_GRID_INV + k]
    b1 = base + N_GRID + k
    d1 = vp[b1 + 1] - vp[b1]
    v1 = vp[b1] + f * d1
    if w == 1.0:
        # exactly the curve of a junction at a data temperature
        return v1, d1 * vp[VP_DEV_GRID_INV + k]
    v0 = vp[b0] + f * d0
    return v0 + w * (v1 - v0), (d0 + w * (d1 - d0)) * vp[VP_DEV_GRID_INV + k]


@jit_inline
def grid_pair(vp, base, w, a):
    """Two adjacent datasheet curves on the kernel's current grid at current ``a`` >= 0 (A),
    blended (1 - w) v_0 + w v_1 (:func:`grid_line`), continued with the last interval beyond
    I_top."""
    k, f = grid_interval(vp, a)
    return grid_line(vp, base, w, k, f)[0]


@jit_inline
def conducting(s, i):
    """The device d of a leg (0 upper IGBT, 1 lower IGBT, 2 upper diode, 3 lower diode) that
    carries current ``i`` (A, > 0 out of the leg) in switch state ``s``: the IGBT of the
    switch that is on if the current flows through it, else the other side's diode."""
    if i > 0.0:
        return 0 if s == 1 else 3
    return 1 if s == 0 else 2


@jit_inline
def device_line(a, vp, x, dev):
    """(v V, dv/di ohm) of device ``dev`` (index, ev_plant.layout: each leg's IGBTs first) at
    current ``a`` >= 0 (A): its part's curve at its junction temperature (TH_SEG, TH_WT, the
    part's temperatures it lies between, ev_plant.power_thermal), with the slope of its grid
    interval; or the hand values' line, V_CE0 + r_CE a, V_F0 + r_F a."""
    igbt = dev % 4 < 2
    if vp[VP_INV_CURVES] > 0.0:
        base = (VP_DEV_IGBT if igbt else VP_DEV_DIODE) + int(x[TH_SEG + dev]) * N_GRID
        k, f = grid_interval(vp, a)
        return grid_line(vp, base, x[TH_WT + dev], k, f)
    if igbt:
        return vp[VP_INV_VCE0] + vp[VP_INV_RCE] * a, vp[VP_INV_RCE]
    return vp[VP_INV_VF0] + vp[VP_INV_RF] * a, vp[VP_INV_RF]


@jit
def device_drop(s, i, vp, x, dev0):
    """Forward drop (V, >= 0) of the device of a leg (its devices from index ``dev0``) that
    conducts current ``i`` (A, > 0 out of the leg into the motor) in switch state ``s``
    (1: upper switch on): the upper IGBT (s = 1, i > 0) or the lower one (s = 0, i < 0),
    otherwise the freewheeling diode that carries it, its curve read at |i|
    (:func:`device_line`): the reference the kernel's held lines are tested against. No
    current, no drop."""
    if i == 0.0:
        return 0.0
    return device_line(abs(i), vp, x, dev0 + conducting(s, i))[0]


@jit
def hold_leg(s, i, vp, x, wk, leg):
    """Start a switching period for leg ``leg`` (0-5: left a b c, right a b c) in switch state
    ``s`` (-1: both switches open, a tripped inverter) with current ``i`` (A) at its start:
    each device that can conduct in the period (the IGBT that is on, both diodes) gets the
    line its curve follows about a_0 = |i| at its junction temperature (:func:`device_line`),
    (v(a_0), dv/di), into ``wk[WK_D + WK_LEG leg:]`` (layout ev_plant.layout), with a_0; the
    IGBT that is off never conducts and keeps what it had. One grid interval for all of them:
    a square root per leg and period."""
    slot = WK_D + WK_LEG * leg
    a = abs(i)
    wk[slot + 8] = a
    dev0 = 4 * leg
    if vp[VP_INV_CURVES] == 0.0:
        for d in range(4):
            wk[slot + 2 * d], wk[slot + 2 * d + 1] = device_line(a, vp, x, dev0 + d)
        return
    k, f = grid_interval(vp, a)
    if s >= 0:
        d = 1 - s           # the IGBT that is on: the upper one (0) for s = 1
        dev = dev0 + d
        base = VP_DEV_IGBT + int(x[TH_SEG + dev]) * N_GRID
        wk[slot + 2 * d], wk[slot + 2 * d + 1] = grid_line(vp, base, x[TH_WT + dev], k, f)
    dev = dev0 + 2
    base = VP_DEV_DIODE + int(x[TH_SEG + dev]) * N_GRID
    wk[slot + 4], wk[slot + 5] = grid_line(vp, base, x[TH_WT + dev], k, f)
    dev = dev0 + 3
    base = VP_DEV_DIODE + int(x[TH_SEG + dev]) * N_GRID
    wk[slot + 6], wk[slot + 7] = grid_line(vp, base, x[TH_WT + dev], k, f)


@jit_inline
def held_drop(d, a, wk, leg):
    """Forward drop (V, >= 0) of device ``d`` (0 upper IGBT, 1 lower IGBT, 2 upper diode,
    3 lower diode) of leg ``leg`` at current ``a`` >= 0 (A) within the present period: on the
    line :func:`hold_leg` holds, v(a_0) + dv/di (a - a_0), about the leg's current a_0 at the
    period's start. The kernel's step is the period: its switch states, its commutations'
    energy and its booked device losses are the period's, and so is the curves' operating
    point. Within a period a leg's current moves by a few amperes about a_0, over which the
    curves are nearly straight above their knee; the line is exact at a_0 (the booked loss)
    and follows the slope either side, so the conduction loss has no bias of the ripple's
    sign (a drop held at v(a_0) would lose r <(a - a_0)^2>)."""
    slot = WK_D + WK_LEG * leg
    c = slot + 2 * d
    return max(0.0, wk[c] + wk[c + 1] * (a - wk[slot + 8]))


@jit_inline
def leg_drop(s, i, wk, leg):
    """Forward drop (V, >= 0) of the device of leg ``leg`` that conducts current ``i`` (A, > 0
    out of the leg) in switch state ``s`` (:func:`conducting`), on its line held for the period
    (:func:`held_drop`); no current, no drop."""
    if i == 0.0:
        return 0.0
    return held_drop(conducting(s, i), abs(i), wk, leg)


@jit_inline
def blanking_diode(i):
    """The diode of a leg that takes its current ``i`` (A, > 0 out of the leg) while both gates
    are off: the lower one (3) for i > 0, the upper one (2) for i < 0."""
    return 3 if i > 0.0 else 2


@jit
def lossy_alpha_beta_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, wk, inv):
    """(v_alpha, v_beta, conduction loss W) of inverter ``inv``'s legs with their devices'
    drops held for the period (:func:`leg_drop`).

    Each leg's pole voltage (to the DC link's negative rail) is s V_dc less the drop in the
    direction of its current: v_k0 = s_k V_dc - sign(i_k) v_dev,k; with an isolated star point
    the motor sees v_alpha = (2 v_a0 - v_b0 - v_c0) / 3, v_beta = (v_b0 - v_c0) / sqrt(3). The
    DC link still delivers V_dc sum s_k i_k, so the motor's input falls short of it by exactly
    sum v_dev,k |i_k|: the conduction loss (sum i_k = 0 removes the star point's voltage)."""
    ia, ib, ic = phase_currents(i_alpha, i_beta)
    da = leg_drop(sa, ia, wk, 3 * inv)
    db = leg_drop(sb, ib, wk, 3 * inv + 1)
    dc = leg_drop(sc, ic, wk, 3 * inv + 2)
    va = sa * v_dc - math.copysign(da, ia)
    vb = sb * v_dc - math.copysign(db, ib)
    vc = sc * v_dc - math.copysign(dc, ic)
    loss = da * abs(ia) + db * abs(ib) + dc * abs(ic)
    return (2.0 * va - vb - vc) / 3.0, (vb - vc) / SQRT3, loss


@jit_inline
def switching_energies(s_old, s_new, i, v_dc, vp):
    """(E_IGBT, E_diode) J of one leg's change of state with current ``i`` (A, > 0 out of the
    leg): a rise with i > 0 or a fall with i < 0 moves the current from a diode to an IGBT
    (E_on in the IGBT that turns on, E_rr in the diode that recovers), the other two from an
    IGBT to a diode (E_off in the IGBT that turns off, none in the diode). A part's curves
    (``vp[VP_INV_CURVES]``): E(|i|) at the test voltage, times V_dc / V_test; the hand values:
    scaled linearly from the reference point, E_ref |i| / I_ref V_dc / V_ref."""
    if s_old == s_new or i == 0.0:
        return 0.0, 0.0
    to_igbt = (s_new == 1) == (i > 0.0)
    a = abs(i)
    if vp[VP_INV_CURVES] > 0.0:
        scale = v_dc / vp[VP_DEV_VTEST]
        k, f = grid_interval(vp, a)
        if to_igbt:
            return (grid_line(vp, VP_DEV_EON, 0.0, k, f)[0] * scale,
                    grid_line(vp, VP_DEV_ERR, 0.0, k, f)[0] * scale)
        return grid_line(vp, VP_DEV_EOFF, 0.0, k, f)[0] * scale, 0.0
    scale = a / vp[VP_INV_IREF] * v_dc / vp[VP_INV_VREF]
    if to_igbt:
        return vp[VP_INV_EON] * scale, vp[VP_INV_EREC] * scale
    return vp[VP_INV_EOFF] * scale, 0.0


@jit
def commutation_energy(s_old, s_new, i, v_dc, vp):
    """Switching energy (J) of one leg's change of state with current ``i`` (A, > 0 out of the
    leg): E_on + E_rr when it moves the current from a diode to an IGBT, E_off from an IGBT
    to a diode (:func:`switching_energies`)."""
    e_t, e_d = switching_energies(s_old, s_new, i, v_dc, vp)
    return e_t + e_d


@jit_inline
def book_leg_losses(x, vp, wk, leg, s_old, s_new, i, b, v_dc, ts):
    """Leg ``leg``'s devices' losses over the coming period into their energies
    (``x[E_DEV:]``, ev_plant.power_thermal), with current ``i`` (A) at its start: the
    commutation's switching energies in the IGBT that switches and the diode that recovers,
    and the conduction at that current for the period (:func:`held_drop`), (1 - b) of it in
    the device of the new state and the blanking's share b in the diode the current takes
    while both gates are off. Returns the switching energy."""
    dev0 = 4 * leg
    e_t, e_d = switching_energies(s_old, s_new, i, v_dc, vp)
    if e_t > 0.0:
        on = (s_new == 1) == (i > 0.0)
        # E_on: the IGBT of the new state; E_off: the IGBT of the old one
        s = s_new if on else s_old
        igbt = 0 if s == 1 else 1
        x[E_DEV + dev0 + igbt] += e_t
        if e_d > 0.0:
            x[E_DEV + dev0 + (3 if igbt == 0 else 2)] += e_d
    if i != 0.0:
        a = abs(i)
        d = conducting(s_new, i)
        x[E_DEV + dev0 + d] += (1.0 - b) * held_drop(d, a, wk, leg) * a * ts
        if b > 0.0:
            blanked = blanking_diode(i)
            x[E_DEV + dev0 + blanked] += b * held_drop(blanked, a, wk, leg) * a * ts
    return e_t + e_d


@jit_inline
def inverter_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, vp, wk, inv):
    """(v_alpha, v_beta, conduction loss W) that one inverter applies in state (S_a, S_b, S_c)
    to the motors whose summed alpha-beta current (A) is (i_alpha, i_beta): ideal switches
    (:func:`alpha_beta_voltage`, no loss), or the devices' drops of
    :func:`lossy_alpha_beta_voltage` where the loss model is on (``vp[VP_INV_ON]``)."""
    if vp[VP_INV_ON] > 0.0:
        return lossy_alpha_beta_voltage(sa, sb, sc, v_dc, i_alpha, i_beta, wk, inv)
    v_alpha, v_beta = alpha_beta_voltage(sa, sb, sc, v_dc)
    return v_alpha, v_beta, 0.0


@jit_inline
def blanked_leg(s, i, e, v_dc, wk, leg):
    """(pole voltage V, DC current A, conduction loss W) of leg ``leg`` in state ``s`` with
    current ``i`` (A, > 0 out of the leg) over a period whose blanking error is ``e``
    (:func:`blanking_error`): its effective state s_eff = s + e, its mean voltage s_eff V_dc
    less the mean drop in the current's direction, (1 - |e|) v_dev(s, i) + |e| v_F(i) where the
    blanking put the current through the diode (:func:`leg_drop`, :func:`held_drop`), and the
    DC current s_eff i. The kernel's step is the period, so the blanking enters as its
    volt-seconds, not its timing within the period."""
    drop = leg_drop(s, i, wk, leg)
    if e != 0.0 and i != 0.0:
        b = abs(e)
        drop = (1.0 - b) * drop + b * held_drop(blanking_diode(i), abs(i), wk, leg)
    s_eff = s + e
    return s_eff * v_dc - math.copysign(drop, i), s_eff * i, drop * abs(i)


@jit_inline
def blanked_inverter(sa, sb, sc, ea, eb, ec, v_dc, i_alpha, i_beta, wk, inv):
    """(v_alpha, v_beta, conduction loss W, DC current A) of one inverter with its legs'
    blanking errors (ea, eb, ec) in the present period (:func:`blanked_leg`), for the summed
    alpha-beta current (A) of its motors; the devices' drops where the loss model is on
    (``vp[VP_INV_ON]``; without it every hand value is 0 and no part is set, so the drops are
    0). i_dc = sum s_eff,k i_k: with i_a + i_b + i_c = 0 the DC link delivers the motors'
    input plus the conduction loss exactly."""
    ia, ib, ic = phase_currents(i_alpha, i_beta)
    va, ia_dc, la = blanked_leg(sa, ia, ea, v_dc, wk, 3 * inv)
    vb, ib_dc, lb = blanked_leg(sb, ib, eb, v_dc, wk, 3 * inv + 1)
    vc, ic_dc, lc = blanked_leg(sc, ic, ec, v_dc, wk, 3 * inv + 2)
    return ((2.0 * va - vb - vc) / 3.0, (vb - vc) / SQRT3, la + lb + lc,
            ia_dc + ib_dc + ic_dc)


@jit_inline
def open_leg(i, band, v_dc, vp, wk, leg):
    """(pole voltage V, DC current A, conduction loss W) of leg ``leg`` with both switches
    open (a tripped inverter, ev_plant.protection) carrying current ``i`` (A, > 0 out of the
    leg): the current flows through the lower diode (i > 0: the pole at the negative rail less
    v_F) or the upper one (i < 0: the positive rail plus v_F) and, once it has died out, the
    diodes block. The blocking is regularised over a conduction band |i| < ``band``: the leg's
    effective state s_eff = (1 - u) / 2, u = clip(i / band, -1, 1), pole voltage s_eff V_dc
    - u v_F, DC current s_eff i and loss |u| v_F |i|, so that the pole power is V_dc i_dc less
    the loss, exactly (the band exchanges energy with the DC link; it dissipates none). In
    the band the leg acts as a resistance V_dc / (2 band) to the link's midpoint, which drives
    a leg's current to zero with a time constant of ~1.5 h for band = V_dc h / (sigma L_s)
    (ev_plant.protection.pack_protection): far shorter than the machine's, and stable for
    RK4 at the substep h of a tripped inverter."""
    u = i / band
    if u > 1.0:
        u = 1.0
    elif u < -1.0:
        u = -1.0
    s_eff = 0.5 * (1.0 - u)
    drop = 0.0
    if vp[VP_INV_ON] > 0.0 and i != 0.0:
        drop = abs(u) * held_drop(blanking_diode(i), abs(i), wk, leg)
    return s_eff * v_dc - u * drop, s_eff * i, drop * abs(i)


@jit_inline
def open_inverter(v_dc, i_alpha, i_beta, vp, wk, inv):
    """(v_alpha, v_beta, conduction loss W, DC current A) of one inverter with all six
    switches open (:func:`open_leg` per leg), for the summed alpha-beta current (A) of its
    motors; the diodes' band is ``vp[VP_PROT_BAND]`` V_dc."""
    ia, ib, ic = phase_currents(i_alpha, i_beta)
    band = vp[VP_PROT_BAND] * v_dc
    va, ia_dc, la = open_leg(ia, band, v_dc, vp, wk, 3 * inv)
    vb, ib_dc, lb = open_leg(ib, band, v_dc, vp, wk, 3 * inv + 1)
    vc, ic_dc, lc = open_leg(ic, band, v_dc, vp, wk, 3 * inv + 2)
    return ((2.0 * va - vb - vc) / 3.0, (vb - vc) / SQRT3, la + lb + lc,
            ia_dc + ib_dc + ic_dc)


@jit_inline
def book_open_leg(x, vp, wk, leg, i, v_dc, ts):
    """An open leg's diode conduction over the coming period into its device's energy
    (``x[E_DEV:]``, :func:`book_leg_losses`'s booking at the period's starting current ``i``,
    A), with :func:`open_leg`'s band; no commutation."""
    if i == 0.0:
        return
    a = abs(i)
    u = min(a / (vp[VP_PROT_BAND] * v_dc), 1.0)
    d = blanking_diode(i)
    x[E_DEV + 4 * leg + d] += u * held_drop(d, a, wk, leg) * a * ts

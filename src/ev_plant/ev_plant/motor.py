"""Induction motor in the stationary alpha-beta frame, flux-linkage states.

State per motor: stator and rotor flux linkages psi_s, psi_r (Wb), amplitude-invariant Clarke
transform (so peak phase quantities, and power p = 1.5 (v_alpha i_alpha + v_beta i_beta)).

    d psi_s / dt = v_s - R_s i_s
    d psi_r / dt = -R_r i_r + j omega_r psi_r,      omega_r = p omega_m (electrical rotor speed)
    psi_s = L_s i_s + L_m i_r,   psi_r = L_m i_s + L_r i_r
    T_e = 1.5 p (psi_s x i_s) = 1.5 p (psi_s_alpha i_s_beta - psi_s_beta i_s_alpha)

Source: the standard dynamic model of the squirrel-cage machine (e.g. Krause, Analysis of
Electric Machinery, ch. 6, or the paper's ref. [6], Takahashi and Noguchi 1986), with
j (a, b) = (-b, a). The model is linear magnetically unless the motor has a magnetising
curve (MotorParams.magnetising_*): then the main flux psi_m = psi_m(|i_m|) i_m / |i_m| of the
magnetising current i_m = i_s + i_r follows that curve, with constant leakages L_ls = L_s -
L_m and L_lr = L_r - L_m, psi_s = L_ls i_s + psi_m, psi_r = L_lr i_r + psi_m
(:func:`currents`); the torque 1.5 p psi_s x i_s = 1.5 p psi_m x i_s holds as it is. Iron loss
(:func:`iron_loss_power`) is an energy drawn by the inverter (the kernel takes it from the DC
link per control tick), not a branch of the circuit: its current, an in-phase component of
~2 % of rated current at the rated point, is left out of the waveforms (docs/plant.md).
"""
from __future__ import annotations

import numpy as np

from ev_common.jit import jit, jit_inline, jit_nrt
from ev_plant.layout import (
    E_CU,
    E_CU_R,
    MP_DET,
    MP_F,
    MP_J,
    MP_KE,
    MP_KH,
    MP_LM,
    MP_LR,
    MP_LS,
    MP_P,
    MP_RR,
    MP_RS,
    MP_RW,
    MP_SAT_I,
    MP_SAT_N,
    MP_SAT_PSI,
    N_MP,
    OMEGA_W,
    PSI,
    VP_GEAR,
    WK_I,
)
from ev_plant.params import MotorParams


def pack_motor(m: MotorParams, wheel_radius_m: float) -> np.ndarray:
    """Parameter row of one wheel for the kernel (layout ``MP_*``): its motor and the rolling
    radius of its tyre (m)."""
    row = np.zeros(N_MP)
    row[MP_RW] = wheel_radius_m
    row[MP_RS], row[MP_RR] = m.r_s_ohm, m.r_r_ohm
    row[MP_LS], row[MP_LR], row[MP_LM] = m.l_s_h, m.l_r_h, m.l_m_h
    row[MP_P], row[MP_J], row[MP_F] = m.pole_pairs, m.j_kg_m2, m.friction_n_m_s_per_rad
    row[MP_DET] = m.l_s_h * m.l_r_h - m.l_m_h ** 2
    row[MP_KH], row[MP_KE] = m.iron_hysteresis_w_per_hz_wb2, m.iron_eddy_w_per_hz2_wb2
    n = len(m.magnetising_current_a)
    if n > MP_SAT_PSI - MP_SAT_I:
        raise ValueError(f'a magnetising curve has at most {MP_SAT_PSI - MP_SAT_I} points, '
                         f'got {n}')
    row[MP_SAT_N] = n
    row[MP_SAT_I:MP_SAT_I + n] = m.magnetising_current_a
    row[MP_SAT_PSI:MP_SAT_PSI + n] = m.magnetising_flux_wb
    return row


@jit_inline
def magnetising_current(w_mag, l_par, mp):
    """|i_m| (A) and |psi_m| (Wb) of a saturating main path where |i_m| = |w| - |psi_m| /
    L_par (w = psi_s / L_ls + psi_r / L_lr, 1 / L_par = 1 / L_ls + 1 / L_lr), |psi_m| on the
    piecewise-linear magnetising curve: h(i) = i + psi_m(i) / L_par - |w| increases with i,
    so the breakpoint interval where it changes sign is found by a scan and the root in it is
    linear. Beyond the last breakpoint the curve goes on with its last slope."""
    n = int(mp[MP_SAT_N])
    i0 = 0.0
    p0 = 0.0
    for k in range(1, n):
        i1, p1 = mp[MP_SAT_I + k], mp[MP_SAT_PSI + k]
        if i1 + p1 / l_par >= w_mag or k == n - 1:
            slope = (p1 - p0) / (i1 - i0)
            # i + (p0 + slope (i - i0)) / L_par = |w|
            i = (w_mag - (p0 - slope * i0) / l_par) / (1.0 + slope / l_par)
            return i, p0 + slope * (i - i0)
        i0, p0 = i1, p1
    return 0.0, 0.0


@jit_inline
def main_field_energy(i_mag, mp):
    """int_0^|psi_m| |i_m| d|psi_m| (J per unit of the alpha-beta 3/2) of a saturating main
    path at magnetising current |i_m| = ``i_mag``: on a segment of slope s, s (i_b^2 - i_a^2)
    / 2."""
    n = int(mp[MP_SAT_N])
    w = 0.0
    for k in range(1, n):
        i0, i1 = mp[MP_SAT_I + k - 1], mp[MP_SAT_I + k]
        slope = (mp[MP_SAT_PSI + k] - mp[MP_SAT_PSI + k - 1]) / (i1 - i0)
        top = i_mag if (i_mag < i1 or k == n - 1) else i1
        if top > i0:
            w += 0.5 * slope * (top * top - i0 * i0)
        if i_mag < i1:
            break
    return w


@jit
def saturated_currents(psa, psb, pra, prb, mp):
    """Stator and rotor currents (A) of a saturating main path (module docstring): psi_m lies
    along w = psi_s / L_ls + psi_r / L_lr, its magnitude from :func:`magnetising_current`,
    and i_s = (psi_s - psi_m) / L_ls, i_r = (psi_r - psi_m) / L_lr."""
    l_ls = mp[MP_LS] - mp[MP_LM]
    l_lr = mp[MP_LR] - mp[MP_LM]
    wa = psa / l_ls + pra / l_lr
    wb = psb / l_ls + prb / l_lr
    w_mag = np.sqrt(wa * wa + wb * wb)
    if w_mag == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    _i, p = magnetising_current(w_mag, l_ls * l_lr / (l_ls + l_lr), mp)
    pma, pmb = p * wa / w_mag, p * wb / w_mag
    return (psa - pma) / l_ls, (psb - pmb) / l_ls, (pra - pma) / l_lr, (prb - pmb) / l_lr


@jit_inline
def currents(psa, psb, pra, prb, mp):
    """Stator and rotor currents (A) from flux linkages.

    Linear: i = L^-1 psi, i_s = (L_r psi_s - L_m psi_r) / D, i_r = (L_s psi_r - L_m psi_s) / D,
    D = L_s L_r - L_m^2; saturating: :func:`saturated_currents`, out of line, so that the
    linear machine's few operations stay inlined in the derivative.
    """
    if mp[MP_SAT_N] > 0.0:
        return saturated_currents(psa, psb, pra, prb, mp)
    inv = 1.0 / mp[MP_DET]
    lm = mp[MP_LM]
    isa = (mp[MP_LR] * psa - lm * pra) * inv
    isb = (mp[MP_LR] * psb - lm * prb) * inv
    ira = (mp[MP_LS] * pra - lm * psa) * inv
    irb = (mp[MP_LS] * prb - lm * psb) * inv
    return isa, isb, ira, irb


@jit
def flux_derivative(psa, psb, pra, prb, isa, isb, ira, irb, va, vb, omega_m, mp):
    """d psi / dt (V) of one motor and its electromagnetic torque (N m).

    Takes the currents from :func:`currents` so that a caller that needs them too (the inverter's
    DC current) computes them once. Returns (dpsa, dpsb, dpra, dprb, torque).
    """
    omega_r = mp[MP_P] * omega_m
    dpsa = va - mp[MP_RS] * isa
    dpsb = vb - mp[MP_RS] * isb
    dpra = -mp[MP_RR] * ira - omega_r * prb
    dprb = -mp[MP_RR] * irb + omega_r * pra
    torque = 1.5 * mp[MP_P] * (psa * isb - psb * isa)
    return dpsa, dpsb, dpra, dprb, torque


@jit
def iron_loss_power(psa, psb, f_hz, mp):
    """Iron loss (W) of one motor: P_fe = (k_h |f| + k_e f^2) |psi_s|^2 (MotorParams.
    iron_loss_w), f the stator (fundamental) frequency in Hz, psi_s the stator flux (Wb)."""
    return (mp[MP_KH] * abs(f_hz) + mp[MP_KE] * f_hz * f_hz) * (psa * psa + psb * psb)


@jit_inline
def motors_derivative(x, mp, vp, v_l, v_r, wk, dx):
    """The four motors' share of dx/dt: their flux derivatives (:func:`flux_derivative`) and
    copper-loss integrals 1.5 (R_s |i_s|^2 + R_r |i_r|^2) and the rotor's share of them
    1.5 R_r |i_r|^2 (for the thermal network, ev_plant.motor_thermal), with the currents that
    the kernel left in ``wk[WK_I:]``. Motors fl and rl (0, 2) see the left inverter's
    alpha-beta voltage ``v_l`` (V), fr and rr (1, 3) the right one's ``v_r``; the shaft speed
    is G omega_wheel.
    Returns the four torques (N m)."""
    gear = vp[VP_GEAR]
    te0 = te1 = te2 = te3 = 0.0
    for m in range(4):
        b = PSI + 4 * m
        isa, isb = wk[WK_I + 4 * m], wk[WK_I + 4 * m + 1]
        ira, irb = wk[WK_I + 4 * m + 2], wk[WK_I + 4 * m + 3]
        va, vb = v_l if m % 2 == 0 else v_r
        d = flux_derivative(x[b], x[b + 1], x[b + 2], x[b + 3], isa, isb, ira, irb, va, vb,
                            gear * x[OMEGA_W + m], mp[m])
        dx[b], dx[b + 1], dx[b + 2], dx[b + 3] = d[0], d[1], d[2], d[3]
        # four scalars, not work-array slots, so that the compiler can keep them in registers
        if m == 0:
            te0 = d[4]
        elif m == 1:
            te1 = d[4]
        elif m == 2:
            te2 = d[4]
        else:
            te3 = d[4]
        dx[E_CU + m] = 1.5 * (mp[m, MP_RS] * (isa * isa + isb * isb)
                              + mp[m, MP_RR] * (ira * ira + irb * irb))
        dx[E_CU_R + m] = 1.5 * (mp[m, MP_RR] * (ira * ira + irb * irb))
    return te0, te1, te2, te3


@jit_nrt
def sine_bench(mp, v_peak_v, f_hz, omega_m_fixed, free_shaft, t_end_s, h_s, t_avg_s):
    """A motor on an ideal balanced sinusoidal supply, for steady-state checks.

    v_s = V (cos 2 pi f t, sin 2 pi f t). With ``free_shaft`` the rotor accelerates from
    ``omega_m_fixed`` under J d omega/dt = T_e - f omega (no load); otherwise the speed is held.
    RK4 with step ``h_s``. Returns (mean torque over the last ``t_avg_s``, final speed).
    """
    n = int(round(t_end_s / h_s))
    n_avg = int(round(t_avg_s / h_s))
    y = np.zeros(5)
    y[4] = omega_m_fixed
    k = np.zeros((4, 5))
    w = 2.0 * np.pi * f_hz
    acc = 0.0
    for i in range(n):
        t = i * h_s
        for stage in range(4):
            if stage == 0:
                ts, ys = t, y.copy()
            elif stage < 3:
                ts, ys = t + 0.5 * h_s, y + 0.5 * h_s * k[stage - 1]
            else:
                ts, ys = t + h_s, y + h_s * k[2]
            va = v_peak_v * np.cos(w * ts)
            vb = v_peak_v * np.sin(w * ts)
            isa, isb, ira, irb = currents(ys[0], ys[1], ys[2], ys[3], mp)
            d = flux_derivative(ys[0], ys[1], ys[2], ys[3], isa, isb, ira, irb, va, vb, ys[4], mp)
            k[stage, 0], k[stage, 1], k[stage, 2], k[stage, 3] = d[0], d[1], d[2], d[3]
            k[stage, 4] = (d[4] - mp[MP_F] * ys[4]) / mp[MP_J] if free_shaft else 0.0
        y = y + h_s / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
        if i >= n - n_avg:
            isa, isb, _ira, _irb = currents(y[0], y[1], y[2], y[3], mp)
            acc += 1.5 * mp[MP_P] * (y[0] * isb - y[1] * isa)
    return acc / max(n_avg, 1), y[4]

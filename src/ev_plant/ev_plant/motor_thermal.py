"""Motor temperatures: each motor's lumped thermal network (ev_plant.params.MotorThermalParams),
advanced once per control tick and coupled back into its resistances.

The three nodes (winding w, rotor r, frame f) obey dT/dt = A T + B u with the inputs
u = (P_cu,s, P_cu,r, P_fe, T_a) (W, W, W, degC):

    A = [[-g_wf / C_w,            0,                     g_wf / C_w],
         [ 0,                    -g_rf / C_r,            g_rf / C_r],
         [ g_wf / C_f,            g_rf / C_f,  -(g_wf + g_rf + g_fa) / C_f]],
    B = [[1 / C_w, 0, 0, 0], [0, 1 / C_r, 0, 0], [0, 0, 1 / C_f, g_fa / C_f]],

g = 1 / R. Over a tick the losses are the tick's means (the copper-loss integrals' change over
the tick; the iron loss, which the kernel holds per tick anyway), so the zero-order-hold
transition is exact: T[k+1] = Phi T[k] + Gamma u[k], Phi = e^(A tc), Gamma = A^-1 (Phi - I) B
(A is invertible: the frame leaks to the ambient). Both are computed once per plant here, from
the eigen-decomposition of A (similar to a symmetric matrix by the capacitances' square roots,
so its eigenvalues are real and negative), and applied by :func:`thermal_tick` in the kernel.
The thermal time constants (minutes) are far longer than a tick (1 ms), so one update per tick
resolves them; the losses' switching-period ripple is the tick mean's.

Source: the standard lumped-parameter thermal network of a TEFC induction machine (e.g.
Boglietti, Cavagnino, Staton, Shanel, Mueller and Mejuto, IEEE Trans. Ind. Electron. 56(3),
2009), reduced to three nodes. Its default values are estimates (plant.yaml gives each).
"""
from __future__ import annotations

import numpy as np

from ev_common.jit import jit
from ev_plant.layout import (
    E_CU,
    E_CU_MARK,
    E_CU_R,
    E_CU_R_MARK,
    MP_ALPHA_R,
    MP_ALPHA_S,
    MP_FEEDBACK,
    MP_GAMMA,
    MP_PHI,
    MP_RR,
    MP_RR_REF,
    MP_RS,
    MP_RS_REF,
    MP_T_AMB,
    MP_T_REF,
    P_FE_M,
    TH_F,
    TH_R,
    TH_W,
)
from ev_plant.params import MotorParams, MotorThermalParams


def network_matrices(th: MotorThermalParams) -> tuple[np.ndarray, np.ndarray]:
    """(A 3 x 3 in 1/s, B 3 x 4) of the network (module docstring)."""
    c = np.array([th.winding_capacitance_j_per_k, th.rotor_capacitance_j_per_k,
                  th.frame_capacitance_j_per_k])
    g_wf, g_rf, g_fa = (1.0 / th.winding_to_frame_k_per_w, 1.0 / th.rotor_to_frame_k_per_w,
                        1.0 / th.frame_to_ambient_k_per_w)
    a = np.array([[-g_wf, 0.0, g_wf],
                  [0.0, -g_rf, g_rf],
                  [g_wf, g_rf, -(g_wf + g_rf + g_fa)]]) / c[:, None]
    b = np.array([[1.0, 0.0, 0.0, 0.0],
                  [0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, 1.0, g_fa]]) / c[:, None]
    return a, b


def tick_matrices(th: MotorThermalParams, tc_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of one tick of ``tc_s`` (module docstring): with D = diag(C)^(1/2), the
    matrix S = D A D^-1 is symmetric, S = Q diag(lambda) Q^T, so Phi = D^-1 Q diag(e^(lambda
    tc)) Q^T D exactly, and Gamma = A^-1 (Phi - I) B."""
    a, b = network_matrices(th)
    d = np.sqrt(np.array([th.winding_capacitance_j_per_k, th.rotor_capacitance_j_per_k,
                          th.frame_capacitance_j_per_k]))
    s = d[:, None] * a / d[None, :]
    lam, q = np.linalg.eigh(0.5 * (s + s.T))
    phi = (q * np.exp(lam * tc_s)) @ q.T
    phi = phi * d[None, :] / d[:, None]
    gamma = np.linalg.solve(a, (phi - np.eye(3)) @ b)
    return phi, gamma


def pack_thermal(row: np.ndarray, m: MotorParams, th: MotorThermalParams, tc_s: float) -> None:
    """The thermal columns (layout ``MP_RS_REF`` ... ``MP_GAMMA``) of one wheel's row."""
    phi, gamma = tick_matrices(th, tc_s)
    row[MP_RS_REF], row[MP_RR_REF] = m.r_s_ohm, m.r_r_ohm
    row[MP_ALPHA_S] = th.stator_temperature_coefficient_per_k
    row[MP_ALPHA_R] = th.rotor_temperature_coefficient_per_k
    row[MP_T_REF], row[MP_T_AMB] = th.reference_temperature_degc, th.ambient_temperature_degc
    row[MP_FEEDBACK] = 1.0 if th.resistance_feedback else 0.0
    row[MP_PHI:MP_PHI + 9] = phi.ravel()
    row[MP_GAMMA:MP_GAMMA + 12] = gamma.ravel()


@jit
def _node(row, i, t_w, t_r, t_f, u0, u1, u2, u3):
    """Row ``i`` of T[k+1] = Phi T[k] + Gamma u[k] (module docstring)."""
    p = MP_PHI + 3 * i
    g = MP_GAMMA + 4 * i
    return row[p] * t_w + row[p + 1] * t_r + row[p + 2] * t_f \
        + row[g] * u0 + row[g + 1] * u1 + row[g + 2] * u2 + row[g + 3] * u3


@jit
def thermal_tick(x, mp, tc):
    """Advance every motor's network by the control tick of ``tc`` (s) that just ended, in
    place: its losses are the mean powers of the tick, the changes of the copper-loss
    integrals since the last update over ``tc`` (stator E_CU - E_CU_R, rotor E_CU_R) and the
    tick's iron loss P_FE_M; then, with resistance feedback, R_s and R_r of the kernel's motor
    rows at the new temperatures. ``mp`` rows hold Phi and Gamma for a tick of ``tc``
    (:func:`pack_thermal`)."""
    for m in range(4):
        row = mp[m]
        e_cu, e_r = x[E_CU + m], x[E_CU_R + m]
        p_r = (e_r - x[E_CU_R_MARK + m]) / tc
        p_s = (e_cu - x[E_CU_MARK + m]) / tc - p_r
        x[E_CU_MARK + m] = e_cu
        x[E_CU_R_MARK + m] = e_r
        t_w, t_r, t_f = x[TH_W + m], x[TH_R + m], x[TH_F + m]
        p_fe, t_a = x[P_FE_M + m], row[MP_T_AMB]
        w = _node(row, 0, t_w, t_r, t_f, p_s, p_r, p_fe, t_a)
        r = _node(row, 1, t_w, t_r, t_f, p_s, p_r, p_fe, t_a)
        f = _node(row, 2, t_w, t_r, t_f, p_s, p_r, p_fe, t_a)
        x[TH_W + m], x[TH_R + m], x[TH_F + m] = w, r, f
        if row[MP_FEEDBACK] > 0.0:
            row[MP_RS] = row[MP_RS_REF] * (1.0 + row[MP_ALPHA_S] * (w - row[MP_T_REF]))
            row[MP_RR] = row[MP_RR_REF] * (1.0 + row[MP_ALPHA_R] * (r - row[MP_T_REF]))

"""Direct torque fuzzy control (DTFC, paper 3.2) of two motors on one inverter, with VMSC.

Per switching period, with the estimator, master strategy and sectors of conventional DTC
(:mod:`ev_controllers.dtc`, steps 1, 2 and 5; in ``mean`` mode both errors are the mean error
and the flux is the mean flux):

1. stage 1 (Mamdani, paper Table 1): e_T = F(eTem1, eTem2), eTem_k = T*_k - T_k (N m), from the
   compiled surface of :func:`ev_controllers.fuzzy.build_dtfc_surface` (bilinear);
2. stage 2 (Mamdani, max-firing): torque state -1 if e_T <= t_lo, +1 if e_T > t_hi, else 0;
   flux state 1 if e_phi = phi* - |psi_master| > phi_0, else 0 (thresholds compiled from the
   memberships, exact: :mod:`ev_controllers.fuzzy`); the vector from the switching table.

Unlike the comparators of conventional DTC the fuzzy stages have no memory (no hysteresis): the
decision is a function of the present errors only. State layout: that of conventional DTC
(``torque_state_front/rear`` hold the argmax set of each motor's error, -1 N, 0 Z, 1 P: what
each motor asks for, and ``torque_conflicts`` counts the periods in which they differ).
Table layout: [n, lo, hi, t_lo, t_hi, phi_0, surface (n x n, row-major over eTem1)]; the last
parameter is the table's CRC-32 (ev_common.switching).
"""
from __future__ import annotations

import numpy as np

from ev_common.jit import jit
from ev_common.switching import SwitchingLaw
from ev_controllers import dtc as _dtc
from ev_controllers.dtc import (
    P_PSI_REF,
    S_C_PHI,
    S_C_T,
    S_C_T_COMBINED,
    S_SECTOR,
    SWITCHING_TABLE,
    apply_vector,
    controlled_flux,
    count_conflict,
    dtc_estimate,
    sector_of,
    torque_errors,
    vmsc_master,
)
from ev_controllers.fuzzy import bilinear_flat, data_file, load_surface
from ev_controllers.params import DtcParams, DtfcParams

PARAM_NAMES = _dtc.TABLE_PARAM_NAMES
STATE_NAMES = _dtc.STATE_NAMES
T_N, T_LO, T_HI, T_TLO, T_THI, T_PHI0, T_SURFACE = range(7)
STAGE = 'dtfc_torque_combiner'


@jit
def _set_index(e, z):
    # the set of largest membership of a stage-1 input: N, Z, P cross at -z/2, z/2
    if e <= -0.5 * z:
        return -1.0
    if e > 0.5 * z:
        return 1.0
    return 0.0


@jit
def dtfc_law(state, params, table, meas, out):
    """DTFC with VMSC (module docstring); the kernel's law contract."""
    dtc_estimate(state, params, meas)
    master = vmsc_master(state, params)
    psi_a, psi_b, psi_mag = controlled_flux(state, params, master)
    n = int(table[T_N])
    e1, e2 = torque_errors(state, params)
    z = 0.5 * table[T_HI]
    state[S_C_T] = _set_index(e1, z)
    state[S_C_T + 1] = _set_index(e2, z)
    count_conflict(state)
    e_t = bilinear_flat(table, T_SURFACE, n, table[T_LO], table[T_HI], e1, e2)
    c_t = 1 if e_t > table[T_THI] else (-1 if e_t <= table[T_TLO] else 0)
    c_phi = 1 if params[P_PSI_REF] - psi_mag > table[T_PHI0] else 0
    state[S_C_PHI] = c_phi
    state[S_C_T_COMBINED] = c_t
    sector = sector_of(psi_a, psi_b)
    state[S_SECTOR] = sector
    apply_vector(state, params, meas, SWITCHING_TABLE[c_phi, c_t + 1, sector - 1], out)


def dtfc_table(p: DtfcParams) -> np.ndarray:
    """The law's table from the configured surface file (errors name the file)."""
    surface, (t_lo, t_hi, phi0) = load_surface(data_file(p.surface_file), STAGE, 3)
    return np.concatenate([[surface.n, surface.lo, surface.hi, t_lo, t_hi, phi0],
                           surface.values.ravel()])


def dtfc(p_dtc: DtcParams, p: DtfcParams, ts_s: float,
         master_mode: int | None = None) -> SwitchingLaw:
    """A fresh DTFC law: conventional DTC's estimator and VMSC parameters, the fuzzy table."""
    return _dtc.dtc_family(dtfc_law, p_dtc, ts_s, master_mode, dtfc_table(p))

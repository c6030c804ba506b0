"""Direct torque neural control (DTNC, paper 3.1, Fig 4) of two motors on one inverter, with VMSC.

Per switching period, with the estimator and VMSC master choice of conventional DTC
(:mod:`ev_controllers.dtc`, steps 1 and 2): the 4-10-10-3 perceptron of
:mod:`ev_controllers.neural` maps

    (eTem1, eTem2, e_phi, theta_s) -> (y_a, y_b, y_c),   S_x = 1 if y_x > 0.5 else 0

with eTem_k = T*_k - T_k (N m), e_phi = phi* - |psi_master| (Wb) and theta_s the angle of the
master's estimated stator flux in (-pi, pi] (rad); the inputs are scaled by 1 N m, 1 N m,
0.01 Wb and pi (the comparator bands and the angle's range), the three errors clipped to
+/- ``CLIP`` scaled units (beyond a few bands the vector no longer depends on the size of an
error; unclipped, the start's 95-band flux error lies far outside anything learnt). The
paper's "3 input neurons" is a slip: section 3.1 lists these four inputs. The net has no
memory: it learns, from
conventional-DTC data, the vector that DTC's hysteresis comparators chose, as a function of the
present errors (training: ev_rig.train; weights ship as data/dtnc_weights.npz).

State layout: that of conventional DTC (``vector`` and ``sector`` as chosen; the flux and
combined torque states stay 0). The two torque states are DTC's three-level comparators on the
net's own torque errors, which the net does not use: what the motors ask for in the terms of
the law it learnt, so that ``torque_conflicts`` counts the periods in which they differ as for
DTC. The last parameter is the weight table's CRC-32 (ev_common.switching).
"""
from __future__ import annotations

import math

import numpy as np

from ev_common.jit import jit, jit_nrt
from ev_common.switching import SwitchingLaw, vector_index
from ev_controllers import dtc as _dtc
from ev_controllers.dtc import (
    P_PSI_REF,
    S_SECTOR,
    S_VECTOR,
    controlled_flux,
    dtc_estimate,
    sector_of,
    torque_comparators,
    torque_errors,
    vmsc_master,
)
from ev_controllers.fuzzy import data_file
from ev_controllers.neural import WORK_SIZE, load_mlp, mlp_forward
from ev_controllers.params import DtcParams, DtncParams

SIZES = (4, 10, 10, 3)
INPUT_SCALE = np.array([1.0, 1.0, 0.01, math.pi])
INPUT_NAMES = ('e_tem1_n_m', 'e_tem2_n_m', 'e_phi_wb', 'theta_s_rad')
CLIP = 5.0
_LIMITS = INPUT_SCALE[:3] * CLIP


def clip_inputs(x: np.ndarray) -> np.ndarray:
    """The law's input clipping (see dtnc_inputs) on an N x 4 array, for training data."""
    out = np.array(x, dtype=float)
    out[:, :3] = np.clip(out[:, :3], -_LIMITS, _LIMITS)
    return out
PARAM_NAMES = _dtc.TABLE_PARAM_NAMES
STATE_NAMES = _dtc.STATE_NAMES


@jit
def dtnc_inputs(state, params, master, x):
    """The net's inputs (unscaled) from the law state after steps 1 and 2 (the master
    strategy's torque errors and regulated flux: ev_controllers.dtc); returns that flux's
    (alpha, beta) for the sector."""
    psi_a, psi_b, psi_mag = controlled_flux(state, params, master)
    x[0], x[1] = torque_errors(state, params)
    x[2] = params[P_PSI_REF] - psi_mag
    x[3] = math.atan2(psi_b, psi_a)
    for i in range(3):
        x[i] = min(max(x[i], -_LIMITS[i]), _LIMITS[i])
    return psi_a, psi_b


@jit_nrt
def dtnc_law(state, params, table, meas, out):
    """DTNC with VMSC (module docstring); the kernel's law contract."""
    dtc_estimate(state, params, meas)
    master = vmsc_master(state, params)
    torque_comparators(state, params)
    work = np.empty(WORK_SIZE + 7)       # one allocation per period: scratch, inputs, outputs
    x = work[WORK_SIZE:WORK_SIZE + 4]
    y = work[WORK_SIZE + 4:]
    psi_a, psi_b = dtnc_inputs(state, params, master, x)
    mlp_forward(table, x, y, work[:WORK_SIZE])
    for j in range(3):
        out[j] = 1 if y[j] > 0.5 else 0
    state[S_SECTOR] = sector_of(psi_a, psi_b)
    state[S_VECTOR] = vector_index(out[0], out[1], out[2])


def dtnc_table(p: DtncParams) -> np.ndarray:
    return load_mlp(data_file(p.weights_file), SIZES).table()


def dtnc(p_dtc: DtcParams, p: DtncParams, ts_s: float,
         master_mode: int | None = None) -> SwitchingLaw:
    """A fresh DTNC law: conventional DTC's estimator and VMSC parameters, the net's table."""
    return _dtc.dtc_family(dtnc_law, p_dtc, ts_s, master_mode, dtnc_table(p))

"""Direct torque neural control (DTNC, paper 3.1, Fig 4) of two motors on one inverter, with VMSC.

Per switching period, with the estimator and VMSC master choice of conventional DTC
(:mod:`ev_controllers.dtc`, steps 1 and 2): the 4-10-10-3 perceptron of
:mod:`ev_controllers.neural` maps

    (eTem1, eTem2, e_phi, theta_s) -> (y_a, y_b, y_c),   S_x = 1 if y_x > 0.5 else 0

with eTem_k = T*_k - T_k (N m), e_phi = phi* - |psi_master| (Wb) and theta_s the angle of the
master's estimated stator flux in (-pi, pi] (rad). The three errors are clipped to +/- their
clips and every input divided by its scale; both come with the weights, chosen by the training
recipe from the errors' distribution at the rig's Ts (ev_rig.train: each clip the 99th
percentile of the error's magnitude in the training data, each scale a third of its clip, so
the clipped inputs span +/- 3, the logsig's working range; theta's scale is pi). At Ts = 50 us
one period moves a torque by ~30 N m, so the torque errors spread over tens of N m: clipped at
a few bands, as the law once was, both torque inputs read the same on almost every sample and
the net could not tell the motors apart. The paper's "3 input neurons" is a slip: section 3.1
lists these four inputs. The net has no memory: it learns, from conventional-DTC data, the
vector that DTC's hysteresis comparators chose, as a function of the present errors (training:
ev_rig.train; weights ship as data/dtnc_weights.npz, and a file trained on another topic
contract's data, or without the clips its scales were chosen with, is refused by name).

State layout: that of conventional DTC (``vector`` and ``sector`` as chosen; the flux and
combined torque states stay 0). The two torque states are DTC's three-level comparators on the
net's own torque errors, which the net does not use: what the motors ask for in the terms of
the law it learnt, so that ``torque_conflicts`` counts the periods in which they differ as for
DTC. The last parameter is the weight table's CRC-32 (ev_common.switching).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ev_common.jit import jit, jit_nrt
from ev_common.switching import SwitchingLaw, vector_index
from ev_common.topics import CONTRACT_VERSION
from ev_controllers import dtc as _dtc
from ev_controllers.dtc import (
    P_PSI_REF,
    S_SECTOR,
    apply_vector,
    controlled_flux,
    dtc_estimate,
    sector_of,
    torque_comparators,
    torque_errors,
    vmsc_master,
)
from ev_controllers.fuzzy import data_file
from ev_controllers.neural import WORK_SIZE, Mlp, NetworkError, load_mlp, mlp_forward
from ev_controllers.params import DtcParams, DtncParams

SIZES = (4, 10, 10, 3)
INPUT_NAMES = ('e_tem1_n_m', 'e_tem2_n_m', 'e_phi_wb', 'theta_s_rad')
#: The table: the clips of eTem1, eTem2 and e_phi (N m, N m, Wb), then the net's
#: (ev_controllers.neural).
T_CLIP, T_NET = 0, 3


def clip_inputs(x: np.ndarray, clip) -> np.ndarray:
    """The law's input clipping (see dtnc_inputs) on an N x 4 array, for training data."""
    out = np.array(x, dtype=float)
    lim = np.asarray(clip, dtype=float)
    out[:, :3] = np.clip(out[:, :3], -lim, lim)
    return out


def load_dtnc_net(path: str | Path) -> Mlp:
    """A DTNC weights file: the 4-10-10-3 net, trained on this topic contract's data, with the
    clips its input scales were chosen with (errors name the file and what is wrong)."""
    net = load_mlp(path, SIZES)
    contract = net.info.get('contract_version')
    if contract != CONTRACT_VERSION:
        raise NetworkError(f'weights file {path}: trained on topic contract '
                           f'{"v" + str(contract) if contract else "v1 or v2"} data, this rig '
                           f'runs v{CONTRACT_VERSION}: retrain it (python -m ev_rig.train dtnc)')
    clip = np.asarray(net.info.get('input_clip', ()), dtype=float)
    if clip.shape != (3,) or not np.all(np.isfinite(clip) & (clip > 0)):
        raise NetworkError(f'weights file {path}: no input_clip (three positive clips of '
                           f'eTem1, eTem2, e_phi) for its input scaling: retrain it (python -m '
                           f'ev_rig.train dtnc)')
    if not np.allclose(net.input_scale[:3], clip / 3.0, rtol=1e-12, atol=0.0):
        raise NetworkError(f'weights file {path}: input scales {net.input_scale[:3].tolist()} '
                           f'are not a third of its clips {clip.tolist()} (the recipe\'s scaling)')
    return net


PARAM_NAMES = _dtc.TABLE_PARAM_NAMES
STATE_NAMES = _dtc.STATE_NAMES


@jit
def dtnc_inputs(state, params, table, master, x):
    """The net's inputs (clipped, unscaled) from the law state after steps 1 and 2 (the master
    strategy's torque errors and regulated flux: ev_controllers.dtc); returns that flux's
    (alpha, beta) for the sector."""
    psi_a, psi_b, psi_mag = controlled_flux(state, params, master)
    x[0], x[1] = torque_errors(state, params)
    x[2] = params[P_PSI_REF] - psi_mag
    x[3] = math.atan2(psi_b, psi_a)
    for i in range(3):
        lim = table[T_CLIP + i]
        x[i] = min(max(x[i], -lim), lim)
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
    psi_a, psi_b = dtnc_inputs(state, params, table, master, x)
    mlp_forward(table[T_NET:], x, y, work[:WORK_SIZE])
    state[S_SECTOR] = sector_of(psi_a, psi_b)
    # the net's three switch states as one vector, through the family's common last step
    # (the current limit's override, the dead-time feedforward, the state's vector memory)
    apply_vector(state, params, meas, vector_index(1 if y[0] > 0.5 else 0,
                                                   1 if y[1] > 0.5 else 0,
                                                   1 if y[2] > 0.5 else 0), out)


def dtnc_table(p: DtncParams) -> np.ndarray:
    """The law's table (T_CLIP, T_NET) from the configured weights file."""
    net = load_dtnc_net(data_file(p.weights_file))
    return np.concatenate([np.asarray(net.info['input_clip'], dtype=float), net.table()])


def dtnc(p_dtc: DtcParams, p: DtncParams, ts_s: float,
         master_mode: int | None = None) -> SwitchingLaw:
    """A fresh DTNC law: conventional DTC's estimator and VMSC parameters, the net's table."""
    return _dtc.dtc_family(dtnc_law, p_dtc, ts_s, master_mode, dtnc_table(p))

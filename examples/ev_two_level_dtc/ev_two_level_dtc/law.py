"""``dtc2``: direct torque control with a two-level torque comparator.

The paper's DTC (ev_controllers.dtc) holds the torque with a zero vector when the torque error
is inside its band (a three-level comparator). This law never applies a zero vector: the torque
state is the sign of the summed torque errors of the side's two motors,

    c_T = +1 if (T*_1 - T_1) + (T*_2 - T_2) >= 0 else -1,

and the vector is the Takahashi table's active vector for (flux state, c_T, sector). It reuses
the paper law's estimator, master strategy (VMSC), flux comparator and table, so it keeps
DTC's parameter and state layout (and every analysis of the rig applies to it). Expected: the
torque reverses every period instead of resting, so the ripple is larger at low speed and the
switching frequency higher; a textbook variant, here to show a plug-in.
"""
from __future__ import annotations

import numpy as np

from ev_common.jit import jit
from ev_common.switching import SwitchingLaw
from ev_controllers import dtc
from ev_controllers.plugins import torque_controller_plugin


@jit
def two_level_dtc_law(state, params, table, meas, out):
    """The rig's switching-law contract (ev_common.switching)."""
    dtc.dtc_estimate(state, params, meas)
    master = dtc.vmsc_master(state, params)
    psi_a, psi_b, psi_mag = dtc.controlled_flux(state, params, master)
    c_phi, _three_level = dtc.dtc_comparators(state, params, psi_mag)
    e_front, e_rear = dtc.torque_errors(state, params)
    c_t = 1 if e_front + e_rear >= 0.0 else -1
    sector = dtc.sector_of(psi_a, psi_b)
    state[dtc.S_SECTOR] = sector
    dtc.apply_vector(state, params, meas, dtc.SWITCHING_TABLE[c_phi, c_t + 1, sector - 1], out)


def make(p, ts_s: float, master_mode: int | None) -> SwitchingLaw:
    """A fresh law from the controllers file's ``dtc`` section (bands, motor model, VMSC)."""
    return SwitchingLaw(two_level_dtc_law, dtc.pack_dtc_params(p.dtc, ts_s, master_mode),
                        np.zeros(dtc.N_STATE))


PLUGIN = torque_controller_plugin(dtc.PARAM_NAMES, dtc.STATE_NAMES, make)

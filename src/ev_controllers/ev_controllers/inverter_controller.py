"""The core of one inverter's controller (left or right side): what its node wraps.

Every control tick it runs the speed loops of its two motors (front, rear) against the wheel
speed reference of its side and writes the torque references into its switching law's
parameters. Those parameters are the tick's command: in tick exchange mode they go to the plant,
which evaluates the law every Ts; in switching mode the controller evaluates the law itself.
"""
from __future__ import annotations

import numpy as np

from ev_common.switching import SwitchingLaw
from ev_controllers import dtc as _dtc
from ev_controllers import dtfc as _dtfc
from ev_controllers import dtnc as _dtnc
from ev_controllers.dtc import P_T_REF
from ev_controllers.params import TORQUE_CONTROLLERS, InverterControllerParams
from ev_controllers.speed import make_speed_controller

SIDES = ('left', 'right')


def make_law_by_name(name: str, p: InverterControllerParams, ts_s: float,
                     master_mode: int = -1) -> SwitchingLaw:
    """A fresh switching law of torque controller ``name`` with the parameters of ``p``: what
    the plant does when it hosts the law a controller names in its command (tick mode)."""
    return _registered(name)[1](p, ts_s, master_mode)


#: name -> (module with PARAM_NAMES and STATE_NAMES, constructor from the controller params)
_LAWS = {
    'dtc': (_dtc, lambda p, ts, mode: _dtc.dtc(p.dtc, ts, mode)),
    'dtfc': (_dtfc, lambda p, ts, mode: _dtfc.dtfc(p.dtc, p.dtfc, ts, mode)),
    'dtnc': (_dtnc, lambda p, ts, mode: _dtnc.dtnc(p.dtc, p.dtnc, ts, mode)),
}
assert tuple(_LAWS) == TORQUE_CONTROLLERS


def _registered(name: str):
    if name not in _LAWS:
        raise ValueError(f'unknown torque controller {name!r}; '
                         f'known: {", ".join(TORQUE_CONTROLLERS)}')
    return _LAWS[name]


def law_names(name: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(parameter names, state names) of law ``name``: the channel names of its topics."""
    module = _registered(name)[0]
    return module.PARAM_NAMES, module.STATE_NAMES


def make_law(p: InverterControllerParams, ts_s: float, master_mode: int = -1) -> SwitchingLaw:
    """A fresh switching law of the configured torque controller."""
    return make_law_by_name(p.torque_controller, p, ts_s, master_mode)


class InverterController:
    """Speed loops and switching-law command of one side."""

    def __init__(self, p: InverterControllerParams, side: str, tc_s: float, ts_s: float,
                 master_mode: int = -1) -> None:
        if side not in SIDES:
            raise ValueError(f'inverter side must be one of {SIDES}, got {side!r}')
        self.p = p
        self.side = side
        self.speed_loops = (make_speed_controller(p, tc_s), make_speed_controller(p, tc_s))
        self.law = make_law(p, ts_s, master_mode)

    def tick(self, omega_ref_rad_per_s: float, omega_front_rad_per_s: float,
             omega_rear_rad_per_s: float) -> np.ndarray:
        """Torque references from the speed loops, into the law parameters; returns them."""
        params = self.law.params
        params[P_T_REF] = self.speed_loops[0].step(omega_ref_rad_per_s, omega_front_rad_per_s)
        params[P_T_REF + 1] = self.speed_loops[1].step(omega_ref_rad_per_s,
                                                        omega_rear_rad_per_s)
        return params

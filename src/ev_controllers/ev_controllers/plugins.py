"""The rig's own controllers as plug-ins (ev_common.plugins): DTC, DTFC and DTNC, PI, FL and
ANN, registered through the entry points of this package's setup.py exactly as a user's are.

A user's package builds its plug-in objects with :func:`torque_controller_plugin` and
:class:`~ev_common.plugins.SpeedControllerPlugin` (docs/plugins.md, and the example under
examples/)."""
from __future__ import annotations

from typing import Callable

from ev_common.plugins import SpeedControllerPlugin, TorqueControllerPlugin
from ev_controllers import dtc as _dtc
from ev_controllers import dtfc as _dtfc
from ev_controllers import dtnc as _dtnc
from ev_controllers.params import InverterControllerParams, load_inverter_controller_params


def load_controller_params(controllers_files: str | None, name: str
                           ) -> InverterControllerParams:
    """The controllers files' parameters with ``torque_controller`` = ``name`` (None: the
    rig's controllers.yaml): what the plant reads to host law ``name``."""
    return load_inverter_controller_params(controllers_files, torque_controller=name)


def torque_controller_plugin(param_names: tuple[str, ...], state_names: tuple[str, ...],
                             make: Callable[[InverterControllerParams, float, int | None],
                                            object],
                             params: type | None = None) -> TorqueControllerPlugin:
    """A torque controller plug-in whose law is built by ``make(params, ts_s, master_mode)``
    from the controllers file's parameters (read by :func:`load_controller_params`);
    ``params``: its own parameters (ev_common.plugins), which ``make`` finds as
    ``params.torque_controller_params``."""
    return TorqueControllerPlugin(tuple(param_names), tuple(state_names), make,
                                  load_controller_params, params)


DTC = torque_controller_plugin(_dtc.PARAM_NAMES, _dtc.STATE_NAMES,
                               lambda p, ts, mode: _dtc.dtc(p.dtc, ts, mode))
DTFC = torque_controller_plugin(_dtfc.PARAM_NAMES, _dtfc.STATE_NAMES,
                                lambda p, ts, mode: _dtfc.dtfc(p.dtc, p.dtfc, ts, mode))
DTNC = torque_controller_plugin(_dtnc.PARAM_NAMES, _dtnc.STATE_NAMES,
                                lambda p, ts, mode: _dtnc.dtnc(p.dtc, p.dtnc, ts, mode))


def _pi(p: InverterControllerParams, tc_s: float):
    from ev_controllers.speed import SpeedPi
    return SpeedPi(p.speed_pi, tc_s, p.friction_brake.reach_n_m)


def _fl(p: InverterControllerParams, tc_s: float):
    from ev_controllers.speed import IncrementalSpeed, fuzzy_speed_map
    return IncrementalSpeed(p.speed_fl, fuzzy_speed_map(p.speed_fl.surface_file), 'FL',
                            p.friction_brake.reach_n_m)


def _ann(p: InverterControllerParams, tc_s: float):
    from ev_controllers.speed import IncrementalSpeed, neural_speed_map
    return IncrementalSpeed(p.speed_ann, neural_speed_map(p.speed_ann.weights_file), 'ANN',
                            p.friction_brake.reach_n_m)


PI = SpeedControllerPlugin(_pi, lambda p: p.speed_pi.torque_limit_n_m)
FL = SpeedControllerPlugin(_fl, lambda p: p.speed_fl.torque_limit_n_m)
ANN = SpeedControllerPlugin(_ann, lambda p: p.speed_ann.torque_limit_n_m)

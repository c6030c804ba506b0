"""The core of one inverter's controller (left or right side): what its node wraps.

Every control tick it runs one speed loop on the mean speed of its two wheels (front, rear)
against the wheel speed reference of its side, splits the loop's output into the motors' torque
reference (within +/- T_max) and the friction brakes' torque (what braking demand the motors
cannot regenerate), and writes the torque reference of both motors into its switching law's
parameters.

One loop per inverter, not per motor: the two motors of a side share one voltage vector, so at
equal speeds they make equal torques whatever their references. Two loops with integrators would
then each integrate its own wheel's small speed error with nothing to correct their difference:
in vehicle mode (front and rear wheels slip differently) their references drift apart without
bound, the torque comparators disagree (one asks for more torque, the other for less) and the
law holds zero vectors while the torque leaves the band (seen on WLTC 3b before this design).
When both wheels turn alike (motor_only, straight or turning: front and rear of a side see the
same reference and load) the mean is either speed and the loop equals a per-motor one bit for
bit. The tick's
command is the law's parameters followed by the two brake torques (:func:`command_names`): in
tick exchange mode the plant evaluates the law every Ts; in switching mode the controller
evaluates the law itself and the plant takes only the brake torques from the command.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ev_common.jit import jit_inline
from ev_common.plugins import torque_controller
from ev_common.speed_loop import CompiledSpeedLoop
from ev_common.switching import SwitchingLaw
from ev_common.topics import BRAKE_CHANNELS
from ev_controllers.dtc import P_PSI_REF, P_T_REF
from ev_controllers.flux import (
    FS_REF,
    N_FLUX_PARAMS,
    N_FLUX_STATE,
    FluxStrategy,
    flux_held_torque,
    flux_reference,
)
from ev_controllers.params import InverterControllerParams
from ev_controllers.speed import make_speed_controller

SIDES = ('left', 'right')


def make_law_by_name(name: str, p: InverterControllerParams, ts_s: float,
                     master_mode: int | None = None) -> SwitchingLaw:
    """A fresh switching law of torque controller ``name`` (any registered one,
    ev_common.plugins) with the parameters of ``p``."""
    return torque_controller(name).make(p, ts_s, master_mode)


def law_names(name: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(parameter names, state names) of law ``name``: the channel names of its topics."""
    plugin = torque_controller(name)
    return plugin.param_names, plugin.state_names


def command_names(name: str) -> tuple[str, ...]:
    """Channel names of /inverter/<side>/command for law ``name``: its parameters, then the
    brake torques of the front and rear wheel (N m at the wheel, >= 0)."""
    return law_names(name)[0] + BRAKE_CHANNELS


@jit_inline
def split_brake(u_n_m, torque_limit_n_m, gear_ratio):
    """(motor torque reference, wheel brake torque) of a speed-loop output ``u`` (N m at the
    motor shaft): the motor takes all of u down to -T_max, the brake
    G max(0, -T_max - u) beyond it (series regenerative braking):

        T* = u, B = 0                            if u >= -T_max
        T* = -T_max, B = G (-T_max - u)          otherwise."""
    if u_n_m >= -torque_limit_n_m:
        return u_n_m, 0.0
    return -torque_limit_n_m, gear_ratio * (-torque_limit_n_m - u_n_m)


#: Per-side constants of :func:`controller_tick`: T_max (N m), the brake gear G, whether a flux
#: strategy runs (1/0).
C_LIMIT, C_GEAR, C_FLUX = range(3)
N_CONSTS = 3


@jit_inline
def controller_tick(loop_fn, loop_state, loop_params, loop_table, flux_state, flux_params,
                    consts, params, omega_ref_rad_per_s, omega_rad_per_s):
    """:meth:`InverterController.tick` on arrays, for a speed loop with a compiled form
    (ev_common.speed_loop): writes the torque reference of both motors (and the flux
    strategy's reference) into the law's ``params`` and returns the wheels' brake torque.
    ``omega``: the mean of the side's two wheel speeds (rad/s)."""
    held = np.nan
    if consts[C_FLUX] != 0.0:
        held = flux_held_torque(flux_state, flux_params, omega_ref_rad_per_s, omega_rad_per_s,
                                params[P_T_REF])
    if not np.isnan(held):
        t_ref = held
        brake = 0.0
        params[P_PSI_REF] = flux_state[FS_REF]
    else:
        u = loop_fn(loop_state, loop_params, loop_table, omega_ref_rad_per_s, omega_rad_per_s)
        t_ref, brake = split_brake(u, consts[C_LIMIT], consts[C_GEAR])
        if consts[C_FLUX] != 0.0:
            params[P_PSI_REF] = flux_reference(flux_state, flux_params, t_ref, omega_rad_per_s)
    params[P_T_REF] = t_ref
    params[P_T_REF + 1] = t_ref
    return brake


@dataclasses.dataclass(frozen=True)
class CompiledController:
    """An inverter controller as :func:`controller_tick` works on it: its speed loop's
    compiled form, the flux strategy's state and constants (empty with the rated flux), the
    per-side constants and the law's parameters (the command's first part). Every array is
    the controller's own: the Python :meth:`InverterController.tick` and the compiled one
    share the state."""

    loop: CompiledSpeedLoop
    flux_state: np.ndarray
    flux_params: np.ndarray
    consts: np.ndarray
    params: np.ndarray


def make_law(p: InverterControllerParams, ts_s: float,
             master_mode: int | None = None) -> SwitchingLaw:
    """A fresh switching law of the configured torque controller."""
    return make_law_by_name(p.torque_controller, p, ts_s, master_mode)


class InverterController:
    """Speed loops and switching-law command of one side."""

    def __init__(self, p: InverterControllerParams, side: str, tc_s: float, ts_s: float,
                 master_mode: int | None = None) -> None:
        if side not in SIDES:
            raise ValueError(f'inverter side must be one of {SIDES}, got {side!r}')
        self.p = p
        self.side = side
        self.speed_loop = make_speed_controller(p, tc_s)
        self.law = make_law(p, ts_s, master_mode)
        self._limit_n_m = p.speed_torque_limit_n_m
        self._gear = p.friction_brake.gear_ratio
        #: None with the rated flux (the paper's): the law keeps dtc.flux_reference_wb
        self.flux = None if p.flux.strategy == 'rated' else FluxStrategy(
            p.flux, p.dtc, p.dtc.flux_reference_wb, self._gear, tc_s)

    def compiled(self) -> CompiledController | None:
        """This controller on arrays for :func:`controller_tick`, or None if its speed loop
        has no compiled form (it then runs in Python, :meth:`tick`)."""
        compiled = getattr(self.speed_loop, 'compiled', None)
        loop = compiled() if compiled is not None else None
        if loop is None:
            return None
        consts = np.zeros(N_CONSTS)
        consts[C_LIMIT] = self._limit_n_m
        consts[C_GEAR] = self._gear
        consts[C_FLUX] = 0.0 if self.flux is None else 1.0
        flux_state, flux_params = ((np.zeros(N_FLUX_STATE), np.zeros(N_FLUX_PARAMS))
                                   if self.flux is None else (self.flux.state, self.flux.params))
        return CompiledController(loop, flux_state, flux_params, consts, self.law.params)

    def tick(self, omega_ref_rad_per_s: float, omega_front_rad_per_s: float,
             omega_rear_rad_per_s: float) -> list[float]:
        """The tick's command (:func:`command_names`): the speed loop's torque reference for
        both motors in the law parameters (and the flux strategy's reference, if any), then
        the front and rear brake torques. While the flux strategy parks or magnetises the
        machine the torque reference is the strategy's (0, or the small magnetising torque) and the
        speed loop is not stepped."""
        params = self.law.params
        omega = 0.5 * (omega_front_rad_per_s + omega_rear_rad_per_s)
        held = None if self.flux is None else self.flux.held_torque(
            omega_ref_rad_per_s, omega, params[P_T_REF])
        if held is not None:
            t_ref, brake = held, 0.0
            params[P_PSI_REF] = self.flux.flux_reference_wb
        else:
            t_ref, brake = split_brake(self.speed_loop.step(omega_ref_rad_per_s, omega),
                                       self._limit_n_m, self._gear)
            if self.flux is not None:
                params[P_PSI_REF] = self.flux.reference(t_ref, omega)
        params[P_T_REF] = t_ref
        params[P_T_REF + 1] = t_ref
        command = params.tolist()
        command.append(brake)
        command.append(brake)
        return command

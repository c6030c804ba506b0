"""Speed controllers, one per motor, run every control tick Tc: PI, fuzzy PI (FL), neural (ANN).

Each has ``step(omega_ref_rad_per_s, omega_rad_per_s) -> torque reference (N m)`` and explicit
state; :func:`make_speed_controller` builds the configured one. Each also has ``compiled()``:
the same loop as a compiled function on arrays (ev_common.speed_loop), which the composed
runner calls inside its compiled tick; the two give the same torque references, bit for bit.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ev_common.jit import jit
from ev_common.speed_loop import CompiledSpeedLoop, py_max, py_min
from ev_controllers.fuzzy import bilinear_flat, data_file, load_surface
from ev_controllers.neural import WORK_SIZE, load_mlp, mlp_forward
from ev_controllers.params import (
    IncrementalSpeedParams,
    InverterControllerParams,
    SpeedPiParams,
)

#: The neural speed controller's network: (e_n, de_n) -> du_n.
ANN_SIZES = (2, 8, 1)


class SpeedPi:
    """Discrete PI with output limit and clamping anti-windup (conditional integration).

        e = omega* - omega,   u = kp e + I,   T* = clip(u, -T_max - B, T_max)
        I <- I + ki tc e      unless u is beyond the limit and e would drive it further

    B (``brake_reach_n_m``) is the friction brakes' share below -T_max (motor-shaft N m,
    ev_controllers.params.FrictionBrakeParams); 0 without brakes.

    Explicit state: ``integral_n_m``. Forward-Euler integration at the tick ``tc_s``; with the
    clamping rule |I| never exceeds T_max + kp |e| of the tick it saturated in, so the recovery
    after a long saturation is immediate (no windup), which is what a PI without the rule lacks.
    """

    __slots__ = ('p', 'tc_s', 'lower_n_m', '_loop')

    def __init__(self, p: SpeedPiParams, tc_s: float, brake_reach_n_m: float = 0.0) -> None:
        self.p = p
        self.tc_s = tc_s
        self.lower_n_m = -p.torque_limit_n_m - brake_reach_n_m
        params = np.zeros(N_PI)
        params[PI_KP] = p.kp_n_m_s_per_rad
        params[PI_KI_TC] = p.ki_n_m_per_rad * tc_s
        params[PI_LIMIT] = p.torque_limit_n_m
        params[PI_LOWER] = self.lower_n_m
        self._loop = CompiledSpeedLoop(pi_step, np.zeros(1), params, np.zeros(0))

    @property
    def integral_n_m(self) -> float:
        return float(self._loop.state[0])

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        """Torque reference (N m) for this tick (:func:`pi_step`)."""
        check_speed_error(omega_ref_rad_per_s - omega_rad_per_s, omega_ref_rad_per_s,
                     omega_rad_per_s, 'PI')
        loop = self._loop
        return loop.fn(loop.state, loop.params, loop.table, omega_ref_rad_per_s, omega_rad_per_s)

    def compiled(self) -> CompiledSpeedLoop:
        """This loop as :func:`pi_step` on its arrays (the state is shared with :meth:`step`)."""
        return self._loop


#: Parameters of :func:`pi_step`.
PI_KP, PI_KI_TC, PI_LIMIT, PI_LOWER = range(4)
N_PI = 4


@jit
def pi_step(state, params, _table, omega_ref, omega):
    """The PI of :class:`SpeedPi` on arrays (state: the integral, N m; params: kp, ki tc, the
    limit, the lower limit); NaN for a non-finite error."""
    e = omega_ref - omega
    if not np.isfinite(e):
        return np.nan
    u = params[PI_KP] * e + state[0]
    limit = params[PI_LIMIT]
    lower = params[PI_LOWER]
    if not ((u >= limit and e > 0.0) or (u <= lower and e < 0.0)):
        state[0] += params[PI_KI_TC] * e
    return py_min(py_max(u, lower), limit)


def check_speed_error(e: float, omega_ref: float, omega: float, name: str) -> None:
    """The ValueError of a non-finite speed error e = omega_ref - omega (rad/s), naming the
    loop ``name`` and both values (every speed loop's ``step``, ev_common.speed_loop)."""
    if not math.isfinite(e):
        raise ValueError(f'speed {name}: non-finite speed error from reference {omega_ref!r} '
                         f'and measurement {omega!r}')


class IncrementalSpeed:
    """Velocity-form controller on a normalised map (ev_controllers.params
    .IncrementalSpeedParams): T*[k] = clip(T*[k-1] + K_u f(e_n, de_n), -T_max - B, T_max),
    B the friction brakes' reach as for :class:`SpeedPi`. The torque reference itself is the
    state, so the limit cannot wind anything up. The first tick has de = 0. Explicit state:
    ``torque_n_m``, ``error_prev_rad_per_s``."""

    __slots__ = ('p', 'fn', 'name', 'lower_n_m', '_loop')

    def __init__(self, p: IncrementalSpeedParams, fn: Callable[[float, float], float],
                 name: str, brake_reach_n_m: float = 0.0) -> None:
        self.p = p
        self.fn = fn
        self.name = name
        self.lower_n_m = -p.torque_limit_n_m - brake_reach_n_m
        params = np.array([p.error_scale_rad_per_s, p.error_change_scale_rad_per_s,
                           p.output_scale_n_m, self.lower_n_m, p.torque_limit_n_m,
                           *getattr(fn, 'extra', ())], dtype=float)
        state = np.zeros(INC_WORK + WORK_SIZE)
        state[INC_E_PREV] = np.nan
        # a map without a compiled step (a plug-in's) runs in Python, on the same state
        step = getattr(fn, 'step', None)
        self._loop = CompiledSpeedLoop(step if step is not None else _python_only, state,
                                       params, getattr(fn, 'table', np.zeros(0)))

    @property
    def torque_n_m(self) -> float:
        return float(self._loop.state[INC_TORQUE])

    @property
    def error_prev_rad_per_s(self) -> float:
        return float(self._loop.state[INC_E_PREV])

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        e = omega_ref_rad_per_s - omega_rad_per_s
        check_speed_error(e, omega_ref_rad_per_s, omega_rad_per_s, self.name)
        loop = self._loop
        if loop.fn is not _python_only:
            return loop.fn(loop.state, loop.params, loop.table, omega_ref_rad_per_s,
                           omega_rad_per_s)
        e_n, de_n = _normalised_errors.py_func(loop.state, loop.params, omega_ref_rad_per_s,
                                               omega_rad_per_s)
        return _incremental_update.py_func(loop.state, loop.params, self.fn(e_n, de_n))

    def compiled(self) -> CompiledSpeedLoop | None:
        """This loop as its map's compiled step (:class:`SpeedMap`) on its arrays (the state is
        shared with :meth:`step`), or None for a map without one."""
        return None if self._loop.fn is _python_only else self._loop


def _python_only(*_args):
    raise TypeError('this speed map has no compiled step')


#: State of the incremental steps: the torque reference, the previous error, then the map's
#: inputs (2), output (1) and scratch (WORK_SIZE).
INC_TORQUE, INC_E_PREV, INC_X, INC_Y, INC_WORK = 0, 1, 2, 4, 5
#: Parameters of the incremental steps, then the map's own (FL: grid n, lo, hi).
INC_ES, INC_DES, INC_OS, INC_LOWER, INC_LIMIT, INC_MAP = range(6)


@jit
def _normalised_errors(state, params, omega_ref, omega):
    """(e_n, de_n) as :meth:`IncrementalSpeed.step` forms them; updates the previous error.
    NaN for a non-finite error."""
    e = omega_ref - omega
    if not np.isfinite(e):
        return np.nan, np.nan
    prev = state[INC_E_PREV]
    de = 0.0 if np.isnan(prev) else e - prev
    state[INC_E_PREV] = e
    e_n = py_min(py_max(e / params[INC_ES], -1.0), 1.0)
    de_n = py_min(py_max(de / params[INC_DES], -1.0), 1.0)
    return e_n, de_n


@jit
def _incremental_update(state, params, du):
    state[INC_TORQUE] = py_min(py_max(state[INC_TORQUE] + params[INC_OS] * du,
                                      params[INC_LOWER]), params[INC_LIMIT])
    return state[INC_TORQUE]


@jit
def fl_step(state, params, table, omega_ref, omega):
    """:meth:`IncrementalSpeed.step` with the fuzzy surface (table: the flat grid)."""
    e_n, de_n = _normalised_errors(state, params, omega_ref, omega)
    if np.isnan(e_n):
        return np.nan
    du = bilinear_flat(table, 0, int(params[INC_MAP]), params[INC_MAP + 1],
                       params[INC_MAP + 2], e_n, de_n)
    return _incremental_update(state, params, du)


@jit
def ann_step(state, params, table, omega_ref, omega):
    """:meth:`IncrementalSpeed.step` with the neural map (table: the network's)."""
    e_n, de_n = _normalised_errors(state, params, omega_ref, omega)
    if np.isnan(e_n):
        return np.nan
    x = state[INC_X:INC_X + 2]
    y = state[INC_Y:INC_Y + 1]
    x[0] = e_n
    x[1] = de_n
    mlp_forward(table, x, y, state[INC_WORK:])
    return _incremental_update(state, params, y[0])


class SpeedMap:
    """A normalised map f(e_n, de_n) of an incremental speed loop, callable from Python, with
    its compiled step (fl_step, ann_step), the map's parameters and its table."""

    def __init__(self, call: Callable[[float, float], float], step, extra: tuple,
                 table: np.ndarray) -> None:
        self._call = call
        self.step = step
        self.extra = extra
        self.table = table

    def __call__(self, e_n: float, de_n: float) -> float:
        return self._call(e_n, de_n)


def fuzzy_speed_map(surface_file: str) -> SpeedMap:
    """The compiled fuzzy PI surface as f(e_n, de_n)."""
    surface, _t = load_surface(data_file(surface_file), 'fuzzy_pi_speed')
    flat = np.ascontiguousarray(surface.values.ravel())
    n, lo, hi = surface.n, surface.lo, surface.hi
    return SpeedMap(lambda e_n, de_n: bilinear_flat(flat, 0, n, lo, hi, e_n, de_n), fl_step,
                    (n, lo, hi), flat)


def neural_speed_map(weights_file: str) -> SpeedMap:
    """The neural speed controller's net as f(e_n, de_n) (compiled forward pass)."""
    table = load_mlp(data_file(weights_file), ANN_SIZES).table()
    x = np.zeros(2)
    y = np.zeros(1)
    work = np.zeros(WORK_SIZE)

    def f(e_n: float, de_n: float) -> float:
        x[0] = e_n
        x[1] = de_n
        mlp_forward(table, x, y, work)
        return float(y[0])
    return SpeedMap(f, ann_step, (), table)


def make_speed_controller(p: InverterControllerParams, tc_s: float):
    """A fresh speed controller of the configured kind, from the registry
    (ev_common.plugins; the rig's PI, FL and ANN are ev_controllers.plugins'): its files are
    read and checked here, its output range extended below -T_max by the friction brakes'
    reach."""
    from ev_common.plugins import speed_controller
    return speed_controller(p.speed_controller).make(p, tc_s)

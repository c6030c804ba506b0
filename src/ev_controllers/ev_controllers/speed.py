"""Speed controllers, one per motor, run every control tick Tc: PI, fuzzy PI (FL), neural (ANN).

Each has ``step(omega_ref_rad_per_s, omega_rad_per_s) -> torque reference (N m)`` and explicit
state; :func:`make_speed_controller` builds the configured one.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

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

    __slots__ = ('p', 'tc_s', 'lower_n_m', 'integral_n_m')

    def __init__(self, p: SpeedPiParams, tc_s: float, brake_reach_n_m: float = 0.0) -> None:
        self.p = p
        self.tc_s = tc_s
        self.lower_n_m = -p.torque_limit_n_m - brake_reach_n_m
        self.integral_n_m = 0.0

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        """Torque reference (N m) for this tick."""
        e = omega_ref_rad_per_s - omega_rad_per_s
        _check_error(e, omega_ref_rad_per_s, omega_rad_per_s, 'PI')
        p = self.p
        u = p.kp_n_m_s_per_rad * e + self.integral_n_m
        limit, lower = p.torque_limit_n_m, self.lower_n_m
        if not ((u >= limit and e > 0.0) or (u <= lower and e < 0.0)):
            self.integral_n_m += p.ki_n_m_per_rad * self.tc_s * e
        return min(max(u, lower), limit)


def _check_error(e: float, omega_ref: float, omega: float, name: str) -> None:
    if not math.isfinite(e):
        raise ValueError(f'speed {name}: non-finite speed error from reference {omega_ref!r} '
                         f'and measurement {omega!r}')


class IncrementalSpeed:
    """Velocity-form controller on a normalised map (ev_controllers.params
    .IncrementalSpeedParams): T*[k] = clip(T*[k-1] + K_u f(e_n, de_n), -T_max - B, T_max),
    B the friction brakes' reach as for :class:`SpeedPi`. The torque reference itself is the
    state, so the limit cannot wind anything up. The first tick has de = 0. Explicit state:
    ``torque_n_m``, ``error_prev_rad_per_s``."""

    __slots__ = ('p', 'fn', 'name', 'lower_n_m', 'torque_n_m', 'error_prev_rad_per_s')

    def __init__(self, p: IncrementalSpeedParams, fn: Callable[[float, float], float],
                 name: str, brake_reach_n_m: float = 0.0) -> None:
        self.p = p
        self.fn = fn
        self.name = name
        self.lower_n_m = -p.torque_limit_n_m - brake_reach_n_m
        self.torque_n_m = 0.0
        self.error_prev_rad_per_s = float('nan')

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        e = omega_ref_rad_per_s - omega_rad_per_s
        _check_error(e, omega_ref_rad_per_s, omega_rad_per_s, self.name)
        p = self.p
        de = 0.0 if math.isnan(self.error_prev_rad_per_s) else e - self.error_prev_rad_per_s
        self.error_prev_rad_per_s = e
        e_n = min(max(e / p.error_scale_rad_per_s, -1.0), 1.0)
        de_n = min(max(de / p.error_change_scale_rad_per_s, -1.0), 1.0)
        self.torque_n_m = min(max(self.torque_n_m + p.output_scale_n_m * self.fn(e_n, de_n),
                                  self.lower_n_m), p.torque_limit_n_m)
        return self.torque_n_m


def fuzzy_speed_map(surface_file: str) -> Callable[[float, float], float]:
    """The compiled fuzzy PI surface as f(e_n, de_n)."""
    surface, _t = load_surface(data_file(surface_file), 'fuzzy_pi_speed')
    flat = np.ascontiguousarray(surface.values.ravel())
    n, lo, hi = surface.n, surface.lo, surface.hi
    return lambda e_n, de_n: bilinear_flat(flat, 0, n, lo, hi, e_n, de_n)


def neural_speed_map(weights_file: str) -> Callable[[float, float], float]:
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
    return f


def make_speed_controller(p: InverterControllerParams, tc_s: float):
    """A fresh speed controller of the configured kind, from the registry
    (ev_common.plugins; the rig's PI, FL and ANN are ev_controllers.plugins'): its files are
    read and checked here, its output range extended below -T_max by the friction brakes'
    reach."""
    from ev_common.plugins import speed_controller
    return speed_controller(p.speed_controller).make(p, tc_s)

"""Speed controllers, one per motor, run every control tick Tc."""
from __future__ import annotations

import math

from ev_controllers.params import SpeedPiParams


class SpeedPi:
    """Discrete PI with output limit and clamping anti-windup (conditional integration).

        e = omega* - omega,   u = kp e + I,   T* = clip(u, -T_max, T_max)
        I <- I + ki tc e      unless u is beyond the limit and e would drive it further

    Explicit state: ``integral_n_m``. Forward-Euler integration at the tick ``tc_s``; with the
    clamping rule |I| never exceeds T_max + kp |e| of the tick it saturated in, so the recovery
    after a long saturation is immediate (no windup), which is what a PI without the rule lacks.
    """

    __slots__ = ('p', 'tc_s', 'integral_n_m')

    def __init__(self, p: SpeedPiParams, tc_s: float) -> None:
        self.p = p
        self.tc_s = tc_s
        self.integral_n_m = 0.0

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        """Torque reference (N m) for this tick."""
        e = omega_ref_rad_per_s - omega_rad_per_s
        if not math.isfinite(e):
            raise ValueError(f'speed PI: non-finite speed error from reference '
                             f'{omega_ref_rad_per_s!r} and measurement {omega_rad_per_s!r}')
        p = self.p
        u = p.kp_n_m_s_per_rad * e + self.integral_n_m
        limit = p.torque_limit_n_m
        if not ((u >= limit and e > 0.0) or (u <= -limit and e < 0.0)):
            self.integral_n_m += p.ki_n_m_per_rad * self.tc_s * e
        return min(max(u, -limit), limit)

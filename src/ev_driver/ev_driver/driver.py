"""The driver's core: what the driver node publishes each vehicle period, from a route or a
trace."""
from __future__ import annotations

import math

from ev_driver.profiles import Route, SpeedTrace, speed_rate_m_per_s2


class Driver:
    """Plays a profile: the /driver/command channel values of the vehicle period of length
    ``tv_s`` that starts at any simulated time."""

    def __init__(self, profile: Route | SpeedTrace, tv_s: float) -> None:
        if not tv_s > 0.0:
            raise ValueError(f'driver: the vehicle period must be > 0 s, got {tv_s!r}')
        self.profile = profile
        self.tv_s = tv_s

    def command(self, t_s: float) -> list[float]:
        """[speed_reference_m_per_s, speed_reference_rate_m_per_s2, steering_angle_rad,
        grade_rad, surface_index_fl .. _rr] (the order of ev_common.topics.DRIVER_CHANNELS) of
        the period [t, t + Tv): the setpoint at t and the speed's rate over the period
        (ev_driver.profiles.speed_rate_m_per_s2)."""
        if not math.isfinite(t_s):
            raise ValueError(f'driver: non-finite time {t_s!r}')
        sp = self.profile.setpoint(t_s)
        return [sp.speed_m_per_s, speed_rate_m_per_s2(self.profile, t_s, self.tv_s),
                sp.steering_angle_rad, sp.grade_rad, *(float(i) for i in sp.surface_indices)]

"""The driver's core: what the driver node publishes each tick, from a route or a trace."""
from __future__ import annotations

import math

from ev_driver.profiles import Route, SpeedTrace


class Driver:
    """Plays a profile: the /driver/command channel values at any simulated time."""

    def __init__(self, profile: Route | SpeedTrace) -> None:
        self.profile = profile

    def command(self, t_s: float) -> list[float]:
        """[speed_reference_m_per_s, steering_angle_rad, grade_rad, surface_index_fl .. _rr]
        (the order of ev_common.topics.DRIVER_CHANNELS)."""
        if not math.isfinite(t_s):
            raise ValueError(f'driver: non-finite time {t_s!r}')
        sp = self.profile.setpoint(t_s)
        return [sp.speed_m_per_s, sp.steering_angle_rad, sp.grade_rad,
                *(float(i) for i in sp.surface_indices)]

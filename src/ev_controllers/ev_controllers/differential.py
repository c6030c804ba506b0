"""Electronic differential (paper section 2.2, eqs 20-22).

    delta_omega = d_w tan(delta) / L_w * V / R_w                                   (22)
    omega*_R = V / R_w - delta_omega / 2,   omega*_L = V / R_w + delta_omega / 2     (20, 21)

V: vehicle speed reference (m/s), delta: steering angle (rad, > 0 turns right, so the right
side is the inner side and slows), d_w: distance between the driving wheels (track, m), L_w:
wheelbase (m), R_w: wheel radius (m). Wheel angular speeds in rad/s; the front and rear wheel of
a side get the same reference (the paper's ED has one reference per side).

For a given steering angle both references are linear in V, so the same map turns the speed
reference's rate dV/dt (m/s2) into the wheels' reference rates (rad/s2): the driver's
steering steps at a vehicle period's start and holds over it, so over the period

    d omega*_L,R / dt = (1 +/- d_w tan(delta) / (2 L_w)) (dV/dt) / R_w

exactly (:func:`wheel_speed_references` of the rate).
"""
from __future__ import annotations

import math

from ev_controllers.params import DifferentialParams


def wheel_speed_references(speed_m_per_s: float, steering_angle_rad: float,
                           p: DifferentialParams) -> tuple[float, float]:
    """(omega*_left, omega*_right) in rad/s, eqs 20-22; of a speed rate (m/s2), the wheels'
    reference rates (rad/s2)."""
    if not (math.isfinite(speed_m_per_s) and math.isfinite(steering_angle_rad)):
        raise ValueError(f'electronic differential: non-finite input speed={speed_m_per_s!r}, '
                         f'steering={steering_angle_rad!r}')
    omega = speed_m_per_s / p.wheel_radius_m
    delta_omega = p.track_width_m * math.tan(steering_angle_rad) / p.wheelbase_m * omega
    return omega + 0.5 * delta_omega, omega - 0.5 * delta_omega

"""``pi2dof``: a PI speed controller with setpoint weighting (two degrees of freedom).

    u = kp (b w* - w) + I,   I <- I + ki Tc (w* - w)   (clamped as the rig's PI),

with b = 0.5 by default: the proportional path sees half a reference step, so a step of the
reference kicks the torque half as hard (less overshoot), while the integral still removes
every steady-state error. Gains and the torque limit are the controllers file's ``speed_pi``;
b is the plug-in's own parameter, ``plugins: {pi2dof: {setpoint_weight: 0.5}}`` in the
controllers file (:class:`Pi2DofParams`).
"""
from __future__ import annotations

import dataclasses

from ev_common.config import require
from ev_common.plugins import SpeedControllerPlugin


@dataclasses.dataclass(frozen=True)
class Pi2DofParams:
    """The plug-in's own parameters: every field has a default and a description."""

    setpoint_weight: float = dataclasses.field(default=0.5, metadata={
        'description': 'b, the weight of the reference in the proportional path (0 to 1)'})

    def __post_init__(self) -> None:
        require(0.0 <= self.setpoint_weight <= 1.0, 'setpoint_weight',
                f'must be within [0, 1], got {self.setpoint_weight!r}')


class SpeedPi2Dof:
    def __init__(self, p, tc_s: float) -> None:
        self.b = p.speed_controller_params.setpoint_weight
        self.kp = p.speed_pi.kp_n_m_s_per_rad
        self.ki = p.speed_pi.ki_n_m_per_rad
        self.limit = p.speed_pi.torque_limit_n_m
        self.lower = -self.limit - p.friction_brake.reach_n_m
        self.tc_s = tc_s
        self.integral_n_m = 0.0

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        e = omega_ref_rad_per_s - omega_rad_per_s
        u = self.kp * (self.b * omega_ref_rad_per_s - omega_rad_per_s) \
            + self.integral_n_m
        if not ((u >= self.limit and e > 0.0) or (u <= self.lower and e < 0.0)):
            self.integral_n_m += self.ki * self.tc_s * e
        return min(max(u, self.lower), self.limit)


PLUGIN = SpeedControllerPlugin(SpeedPi2Dof, lambda p: p.speed_pi.torque_limit_n_m, Pi2DofParams)

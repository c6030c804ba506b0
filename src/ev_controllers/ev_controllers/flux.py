"""Flux strategies of an inverter controller: the stator-flux reference its switching law gets.

``rated`` (the paper's, the default): the DTC section's ``flux_reference_wb`` at every load.

``loss_minimising``: the flux that minimises copper + iron loss at the torque asked, from the
controller's model of the machine (the DTC section's circuit, ev_controllers.params.DtcParams,
and this section's iron loss; steady state, rotor-flux frame, amplitude-invariant
quantities, i_d = psi_r / L_m, i_q = T L_r / (1.5 p L_m psi_r), rotor current -(L_m / L_r) i_q):

    P_cu = 1.5 (R_s i_d^2 + (R_s + R_r L_m^2 / L_r^2) i_q^2)
    P_fe = c(f) |psi_s|^2,   c(f) = k_h f + k_e f^2,
    |psi_s|^2 = (L_s / L_m)^2 psi_r^2 + (sigma L_s i_q)^2

so P(psi_r) = A psi_r^2 + B T^2 / psi_r^2 with

    A = 1.5 R_s / L_m^2 + c (L_s / L_m)^2,
    B = (1.5 (R_s + R_r L_m^2 / L_r^2) + c sigma^2 L_s^2) (L_r / (1.5 p L_m))^2,

whose minimum is at psi_r* = (B / A)^(1/4) sqrt(|T|), where copper-and-iron loss of the flux
equals that of the torque current (the classic result of loss-minimising control of induction
machines, e.g. Kirschen, Novotny and Lipo, IEEE Trans. IA 1987). The law regulates the stator
flux, so psi_r* is converted to |psi_s| by the line above. f is the controller's estimate of
the stator frequency, p omega_m / 2 pi (the slip frequency, a few per cent, is neglected).

Limits, and why:

- at most the rated flux (no saturation model; the 98 N m rated torque needs it);
- at least ``minimum_flux_wb``: with the stator flux imposed, the torque of the machine cannot
  exceed its breakdown torque 1.5 p (1 - sigma) psi_s^2 / (2 sigma L_s) (739 psi_s^2 N m here),
  so a floor of 0.45 Wb keeps the 150 N m limit reachable at once from any light load;
- a rate limit ``rate_limit_wb_per_s`` on the reference: under an imposed stator flux the rotor
  flux follows with sigma L_r / R_r (~9 ms here), not the rotor time constant L_r / R_r
  (~0.3 s) of a current-fed machine, so the limit is what keeps the torque smooth while the
  flux moves;
- pre-magnetisation: a machine parked (wheel reference and speed below
  ``standstill_speed_rad_per_s`` for ``standstill_hold_s`` with a torque reference below
  ``standstill_torque_n_m``) is de-energised (flux reference 0, no torque) so that it draws no
  magnetising current at rest. A run starts parked (the plant starts unmagnetised). When a
  speed is asked, the controller first magnetises the machine for ``premagnetisation_s``,
  about three rotor-flux time constants (sigma L_r / R_r), at the floor flux with the small
  torque reference ``premagnetisation_torque_n_m`` toward the speed asked (a DTC law applies
  active vectors, which build the flux, only while the torque is off its reference: at a
  torque hold it applies zero vectors), with the speed loop waiting; then the loop takes over.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from ev_common.config import require

if TYPE_CHECKING:
    from ev_controllers.params import DtcParams

#: ``rated``: the DTC section's flux at every load (paper); ``loss_minimising``: see module.
FLUX_STRATEGIES = ('rated', 'loss_minimising')


@dataclasses.dataclass(frozen=True)
class FluxParams:
    """The flux strategy, the iron-loss model and the limits it needs (the machine's circuit is
    the DTC section's: the controller's knowledge, not the plant's truth)."""

    #: One of FLUX_STRATEGIES.
    strategy: str
    #: The iron-loss model P_fe = (k_h f + k_e f^2) psi_s^2 (0 and 0: copper loss only).
    iron_hysteresis_w_per_hz_wb2: float
    iron_eddy_w_per_hz2_wb2: float
    minimum_flux_wb: float
    rate_limit_wb_per_s: float
    standstill_speed_rad_per_s: float
    standstill_torque_n_m: float
    standstill_hold_s: float
    premagnetisation_s: float
    #: The torque reference while magnetising (N m), just beyond the torque band: with a
    #: torque hold a DTC table applies only zero vectors, and the flux would never build.
    premagnetisation_torque_n_m: float

    def __post_init__(self) -> None:
        require(self.strategy in FLUX_STRATEGIES, 'strategy',
                f'unknown flux strategy {self.strategy!r}; known: {", ".join(FLUX_STRATEGIES)}')
        for name in ('minimum_flux_wb', 'rate_limit_wb_per_s'):
            value = getattr(self, name)
            require(value > 0.0 and math.isfinite(value), name, f'must be > 0, got {value!r}')
        for name in ('iron_hysteresis_w_per_hz_wb2', 'iron_eddy_w_per_hz2_wb2',
                     'standstill_speed_rad_per_s', 'standstill_torque_n_m', 'standstill_hold_s',
                     'premagnetisation_s', 'premagnetisation_torque_n_m'):
            value = getattr(self, name)
            require(value >= 0.0 and math.isfinite(value), name, f'must be >= 0, got {value!r}')


def iron_coefficient_w_per_wb2(p: FluxParams, f_hz: float) -> float:
    """c(f) = k_h |f| + k_e f^2 (W / Wb^2): P_fe = c |psi_s|^2."""
    return p.iron_hysteresis_w_per_hz_wb2 * abs(f_hz) + p.iron_eddy_w_per_hz2_wb2 * f_hz * f_hz


def optimal_rotor_flux_wb(p: FluxParams, m: DtcParams, torque_n_m: float,
                          f_hz: float) -> float:
    """psi_r* = (B / A)^(1/4) sqrt(|T|) (module docstring), Wb, for machine ``m``."""
    c = iron_coefficient_w_per_wb2(p, f_hz)
    a = 1.5 * m.r_s_ohm / m.l_m_h ** 2 + c * (m.l_s_h / m.l_m_h) ** 2
    b = ((1.5 * (m.r_s_ohm + m.r_r_ohm * (m.l_m_h / m.l_r_h) ** 2)
          + c * (m.sigma * m.l_s_h) ** 2) * (m.l_r_h / (1.5 * m.pole_pairs * m.l_m_h)) ** 2)
    return (b / a) ** 0.25 * math.sqrt(abs(torque_n_m))


def stator_flux_wb(m: DtcParams, rotor_flux_wb: float, torque_n_m: float) -> float:
    """|psi_s| = sqrt((L_s / L_m psi_r)^2 + (sigma L_s i_q)^2) in steady state, Wb."""
    if rotor_flux_wb <= 0.0:
        return 0.0
    i_q = torque_n_m * m.l_r_h / (1.5 * m.pole_pairs * m.l_m_h * rotor_flux_wb)
    return math.hypot(m.l_s_h / m.l_m_h * rotor_flux_wb, m.sigma * m.l_s_h * i_q)


def loss_minimising_flux_wb(p: FluxParams, m: DtcParams, rated_flux_wb: float,
                            torque_n_m: float, omega_m_rad_per_s: float) -> float:
    """The stator-flux reference of the loss-minimising strategy, in [minimum, rated] (Wb)."""
    f_hz = m.pole_pairs * omega_m_rad_per_s / (2.0 * math.pi)
    psi_r = optimal_rotor_flux_wb(p, m, torque_n_m, f_hz)
    psi_s = stator_flux_wb(m, psi_r, torque_n_m)
    return min(max(psi_s, p.minimum_flux_wb), rated_flux_wb)


class FluxStrategy:
    """The loss-minimising flux reference of one inverter, tick by tick (module docstring).

    Both motors of the side get one flux reference (their law regulates one flux); it follows
    the side's torque reference and mean wheel speed.
    """

    def __init__(self, p: FluxParams, m: DtcParams, rated_flux_wb: float, gear_ratio: float,
                 tc_s: float) -> None:
        if p.strategy != 'loss_minimising':
            raise ValueError(f'FluxStrategy runs the loss_minimising strategy, not {p.strategy!r}')
        self.p = p
        self._m, self._rated = m, rated_flux_wb
        self._gear = gear_ratio
        self._step_wb = p.rate_limit_wb_per_s * tc_s
        self._hold_ticks = round(p.standstill_hold_s / tc_s)
        self._premag_ticks = round(p.premagnetisation_s / tc_s)
        #: the reference last given (Wb)
        self.flux_reference_wb = 0.0
        self._still_ticks = 0
        # the plant starts unmagnetised, as a parked machine: magnetised when a speed is asked
        self._parked = True
        self._premag_left = 0

    def held_torque(self, omega_ref_rad_per_s: float, omega_rad_per_s: float,
                    last_torque_reference_n_m: float) -> float | None:
        """Start of a tick: the torque reference to hold while the machine is parked (0) or
        being magnetised (``premagnetisation_torque_n_m`` toward the speed asked), or None
        when the speed loop runs; updates the standstill state."""
        eps = self.p.standstill_speed_rad_per_s
        still = abs(omega_ref_rad_per_s) < eps and abs(omega_rad_per_s) < eps
        self._still_ticks = self._still_ticks + 1 if still else 0
        if self._parked:
            if still:
                self.flux_reference_wb = 0.0
                return 0.0
            self._parked = False
            self._premag_left = self._premag_ticks
        elif (self._premag_left == 0 and self._still_ticks >= self._hold_ticks > 0
              and abs(last_torque_reference_n_m) < self.p.standstill_torque_n_m):
            self._parked = True
            self.flux_reference_wb = 0.0
            return 0.0
        if self._premag_left > 0:
            self._premag_left -= 1
            self.flux_reference_wb = self.p.minimum_flux_wb
            return math.copysign(self.p.premagnetisation_torque_n_m, omega_ref_rad_per_s)
        return None

    def reference(self, torque_reference_n_m: float, omega_rad_per_s: float) -> float:
        """The tick's flux reference (Wb) for the torque reference the speed loop gave, the
        optimum moved toward by at most the rate limit."""
        target = loss_minimising_flux_wb(self.p, self._m, self._rated, torque_reference_n_m,
                                         self._gear * omega_rad_per_s)
        step = min(max(target - self.flux_reference_wb, -self._step_wb), self._step_wb)
        self.flux_reference_wb += step
        return self.flux_reference_wb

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

import numpy as np

from ev_common.config import require
from ev_common.jit import jit_inline
from ev_common.speed_loop import py_max, py_min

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


#: The strategy's constants (:func:`flux_parameters`), in one array for its compiled form.
(FP_KH, FP_KE, FP_POLES, FP_A_CU, FP_A_FE, FP_B_CU, FP_B_FE, FP_B_SCALE, FP_LS_LM, FP_SIGMA_LS,
 FP_IQ_SCALE, FP_MIN, FP_RATED, FP_GEAR, FP_STEP, FP_EPS, FP_T_STILL, FP_HOLD, FP_PREMAG,
 FP_PREMAG_T) = range(20)
N_FLUX_PARAMS = 20
#: The strategy's state: the reference last given (Wb), the ticks at standstill, parked (1/0),
#: the magnetising ticks left.
FS_REF, FS_STILL, FS_PARKED, FS_PREMAG = range(4)
N_FLUX_STATE = 4


def flux_parameters(p: FluxParams, m: DtcParams, rated_flux_wb: float, gear_ratio: float = 1.0,
                    tc_s: float = 1.0) -> np.ndarray:
    """The constants of the module docstring's A, B and |psi_s| for machine ``m``, the limits
    and the standstill logic's counts in ticks of ``tc_s``, as :func:`flux_target_wb` and
    :func:`flux_held_torque` read them."""
    fp = np.zeros(N_FLUX_PARAMS)
    fp[FP_KH] = p.iron_hysteresis_w_per_hz_wb2
    fp[FP_KE] = p.iron_eddy_w_per_hz2_wb2
    fp[FP_POLES] = m.pole_pairs
    fp[FP_A_CU] = 1.5 * m.r_s_ohm / m.l_m_h ** 2
    fp[FP_A_FE] = (m.l_s_h / m.l_m_h) ** 2
    fp[FP_B_CU] = 1.5 * (m.r_s_ohm + m.r_r_ohm * (m.l_m_h / m.l_r_h) ** 2)
    fp[FP_B_FE] = (m.sigma * m.l_s_h) ** 2
    fp[FP_B_SCALE] = (m.l_r_h / (1.5 * m.pole_pairs * m.l_m_h)) ** 2
    fp[FP_LS_LM] = m.l_s_h / m.l_m_h
    fp[FP_SIGMA_LS] = m.sigma * m.l_s_h
    fp[FP_IQ_SCALE] = m.l_r_h / (1.5 * m.pole_pairs * m.l_m_h)
    fp[FP_MIN] = p.minimum_flux_wb
    fp[FP_RATED] = rated_flux_wb
    fp[FP_GEAR] = gear_ratio
    fp[FP_STEP] = p.rate_limit_wb_per_s * tc_s
    fp[FP_EPS] = p.standstill_speed_rad_per_s
    fp[FP_T_STILL] = p.standstill_torque_n_m
    fp[FP_HOLD] = round(p.standstill_hold_s / tc_s)
    fp[FP_PREMAG] = round(p.premagnetisation_s / tc_s)
    fp[FP_PREMAG_T] = p.premagnetisation_torque_n_m
    return fp


@jit_inline
def flux_target_wb(fp, torque_n_m, omega_m_rad_per_s):
    """The stator-flux reference of the loss-minimising strategy (Wb) at torque T (N m) and
    shaft speed omega_m (rad/s): f = p omega_m / 2 pi, c(f) = k_h |f| + k_e f^2,
    psi_r* = (B / A)^(1/4) sqrt(|T|), its |psi_s| in steady state, within [minimum, rated]."""
    f_hz = fp[FP_POLES] * omega_m_rad_per_s / (2.0 * math.pi)
    c = fp[FP_KH] * abs(f_hz) + fp[FP_KE] * f_hz * f_hz
    a = fp[FP_A_CU] + c * fp[FP_A_FE]
    b = (fp[FP_B_CU] + c * fp[FP_B_FE]) * fp[FP_B_SCALE]
    psi_r = (b / a) ** 0.25 * math.sqrt(abs(torque_n_m))
    psi_s = 0.0
    if psi_r > 0.0:
        i_q = torque_n_m * fp[FP_IQ_SCALE] / psi_r
        psi_s = math.hypot(fp[FP_LS_LM] * psi_r, fp[FP_SIGMA_LS] * i_q)
    return py_min(py_max(psi_s, fp[FP_MIN]), fp[FP_RATED])


def loss_minimising_flux_wb(p: FluxParams, m: DtcParams, rated_flux_wb: float,
                            torque_n_m: float, omega_m_rad_per_s: float) -> float:
    """The stator-flux reference of the loss-minimising strategy, in [minimum, rated] (Wb)."""
    return float(flux_target_wb(flux_parameters(p, m, rated_flux_wb), torque_n_m,
                                omega_m_rad_per_s))


@jit_inline
def flux_held_torque(fs, fp, omega_ref_rad_per_s, omega_rad_per_s, last_torque_reference_n_m):
    """Start of a tick: the torque reference to hold while the machine is parked (0) or being
    magnetised (the magnetising torque toward the speed asked), or NaN when the speed loop
    runs; updates the standstill state ``fs`` (module docstring)."""
    eps = fp[FP_EPS]
    still = abs(omega_ref_rad_per_s) < eps and abs(omega_rad_per_s) < eps
    fs[FS_STILL] = fs[FS_STILL] + 1.0 if still else 0.0
    if fs[FS_PARKED] != 0.0:
        if still:
            fs[FS_REF] = 0.0
            return 0.0
        fs[FS_PARKED] = 0.0
        fs[FS_PREMAG] = fp[FP_PREMAG]
    elif (fs[FS_PREMAG] == 0.0 and fs[FS_STILL] >= fp[FP_HOLD] and fp[FP_HOLD] > 0.0
          and abs(last_torque_reference_n_m) < fp[FP_T_STILL]):
        fs[FS_PARKED] = 1.0
        fs[FS_REF] = 0.0
        return 0.0
    if fs[FS_PREMAG] > 0.0:
        fs[FS_PREMAG] -= 1.0
        fs[FS_REF] = fp[FP_MIN]
        return math.copysign(fp[FP_PREMAG_T], omega_ref_rad_per_s)
    return np.nan


@jit_inline
def flux_reference(fs, fp, torque_reference_n_m, omega_rad_per_s):
    """The tick's flux reference (Wb) for the torque reference the speed loop gave at the
    side's mean wheel speed: the optimum at the shaft, moved toward by at most the rate
    limit."""
    target = flux_target_wb(fp, torque_reference_n_m, fp[FP_GEAR] * omega_rad_per_s)
    step = py_min(py_max(target - fs[FS_REF], -fp[FP_STEP]), fp[FP_STEP])
    fs[FS_REF] += step
    return fs[FS_REF]


def fresh_flux_state() -> np.ndarray:
    """A run's start: the plant starts unmagnetised, as a parked machine, magnetised when a
    speed is asked."""
    fs = np.zeros(N_FLUX_STATE)
    fs[FS_PARKED] = 1.0
    return fs


class FluxStrategy:
    """The loss-minimising flux reference of one inverter, tick by tick (module docstring):
    :func:`flux_held_torque` and :func:`flux_reference` on this object's arrays, which the
    composed runner's compiled tick works on as well.

    Both motors of the side get one flux reference (their law regulates one flux); it follows
    the side's torque reference and mean wheel speed.
    """

    def __init__(self, p: FluxParams, m: DtcParams, rated_flux_wb: float, gear_ratio: float,
                 tc_s: float) -> None:
        if p.strategy != 'loss_minimising':
            raise ValueError(f'FluxStrategy runs the loss_minimising strategy, not {p.strategy!r}')
        self.p = p
        self.params = flux_parameters(p, m, rated_flux_wb, gear_ratio, tc_s)
        self.state = fresh_flux_state()

    @property
    def flux_reference_wb(self) -> float:
        """The reference last given (Wb)."""
        return float(self.state[FS_REF])

    def held_torque(self, omega_ref_rad_per_s: float, omega_rad_per_s: float,
                    last_torque_reference_n_m: float) -> float | None:
        """Start of a tick: the torque reference to hold while the machine is parked or being
        magnetised, or None when the speed loop runs (:func:`flux_held_torque`)."""
        held = flux_held_torque(self.state, self.params, omega_ref_rad_per_s, omega_rad_per_s,
                                last_torque_reference_n_m)
        return None if math.isnan(held) else held

    def reference(self, torque_reference_n_m: float, omega_rad_per_s: float) -> float:
        """The tick's flux reference (Wb) (:func:`flux_reference`)."""
        return flux_reference(self.state, self.params, torque_reference_n_m, omega_rad_per_s)

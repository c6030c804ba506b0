"""Energy and speed-tolerance analysis of a recorded run (ROS-free; inputs are bag arrays).

**Energy per phase.** The plant integrates every power flow as a state (ev_plant.kernel:
chemical OCV i_bat, battery R_b i_bat^2, copper, motor friction, tyre slip, brakes, road and
grade work) and publishes the running integrals on /plant/state every tick. A phase's figure is
the difference of a channel between the ticks that bound the phase, so the split needs no
integration here and closes exactly as far as the plant's RK4 does:

    E_chem + W_ext = E_batt + E_cu + E_fric + E_tyre + E_brake          (losses)
                     + W_road + W_grade + dKE_body                       (tractive work)
                     + dKE_rot + dW_mag + dW_C + residual                (stored energy)

E_chem is what the cells give up (OCV x current); the battery's terminals deliver
E_chem - E_batt = drawn - returned. Tractive work at the wheels is what the tyres' forces do on
the body: the road load (rolling, aero) plus the grade plus the change of the body's kinetic
energy (vehicle mode; in motor_only the road load acts at each wheel and there is no body).

**Road-load cross-check** (vehicle mode): the closed-form tractive work of the *trace* itself,
with v(t) piecewise linear between its samples (as the driver follows it):

    W = sum over segments [ 1/2 M (v1^2 - v0^2) + C_rr M g d + 1/2 rho A C_d int v^3 dt ],
    d = dt (v0 + v1) / 2,  int v^3 dt = dt (v0^3 + v0^2 v1 + v0 v1^2 + v1^3) / 4,

against the simulated W_road + W_grade + dKE_body: they differ by what the car did not follow
of the trace (within the speed tolerance) and by the smooth start of the rolling resistance.

**Copper loss by current component** (:func:`copper_loss_split`): from the plant's stator
flux and current of each recorded switching period, in the rotor-flux frame (amplitude-invariant
quantities, as the plant's):

    psi_r = (L_r / L_m) (psi_s - sigma L_s i_s),   i_r = (psi_r - L_m i_s) / L_r,
    i_d, i_q = the components of i_s along and across psi_r (i_rd, i_rq those of i_r),
    P_cu = 1.5 (R_s i_d^2 + R_r i_rd^2)  +  1.5 (R_s i_q^2 + R_r i_rq^2)
           magnetising                      torque-producing

(the two terms sum to the plant's 1.5 (R_s |i_s|^2 + R_r |i_r|^2) exactly: the frame is
orthogonal). In steady state i_rd = 0 and i_d = |psi_r| / L_m, the magnetising current; the
torque, 1.5 p (L_m / L_r) |psi_r| i_q, takes i_q and the rotor current with it. Over a
switching period the currents are linear in time (one vector held, the frame turning by
w_e Ts, ~0.02 rad at 70 km/h), so a component a's mean square over the period from its values
a0, a1 at the period's ends is (a0^2 + a0 a1 + a1^2) / 3 (:func:`copper_loss_split_j`); a
period sampled at its start only would count the ripple's extremes.

**GTR 15 speed tolerance** (UN GTR No. 15, 8.2.4 / Annex 6 2.6.8.3.1.2): the upper limit is
2 km/h above the highest point of the trace within +/-1 s of the instant, the lower limit 2 km/h
below the lowest point within +/-1 s.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from ev_common.units import KM_PER_H_PER_M_PER_S, M_PER_S_PER_KM_PER_H
from ev_plant.params import GRAVITY_M_PER_S2

GTR15_SPEED_KM_PER_H = 2.0
GTR15_TIME_S = 1.0


@dataclasses.dataclass(frozen=True)
class EnergyBreakdown:
    """Energy flows over [t_start_s, t_end_s) of a run (J unless named otherwise)."""

    name: str
    t_start_s: float
    t_end_s: float
    distance_m: float
    drawn_j: float               # battery terminals, discharge
    returned_j: float            # battery terminals, charge (regeneration)
    chemical_j: float
    external_j: float
    battery_loss_j: float
    copper_loss_j: float
    friction_loss_j: float
    tyre_loss_j: float
    brake_loss_j: float
    road_work_j: float           # rolling resistance and aero drag
    grade_work_j: float
    delta_body_kinetic_j: float
    delta_stored_j: float        # rotating parts, magnetic fields, DC-link capacitor
    soc_start: float
    soc_end: float
    #: inverter losses (0 with ideal switches; a bag from before the loss model has none)
    inverter_conduction_loss_j: float = 0.0
    inverter_switching_loss_j: float = 0.0
    #: the motors' iron loss (0 without the iron-loss model; a bag from before it has none)
    iron_loss_j: float = 0.0

    @property
    def net_j(self) -> float:
        return self.drawn_j - self.returned_j

    @property
    def tractive_j(self) -> float:
        """Work of the tyres on the body: road load + grade + change of its kinetic energy."""
        return self.road_work_j + self.grade_work_j + self.delta_body_kinetic_j

    @property
    def losses_j(self) -> float:
        return (self.battery_loss_j + self.copper_loss_j + self.friction_loss_j
                + self.tyre_loss_j + self.brake_loss_j + self.inverter_loss_j
                + self.iron_loss_j)

    @property
    def inverter_loss_j(self) -> float:
        return self.inverter_conduction_loss_j + self.inverter_switching_loss_j

    @property
    def residual_j(self) -> float:
        """chemical + external - losses - tractive - stored: the balance's error."""
        return (self.chemical_j + self.external_j - self.losses_j - self.tractive_j
                - self.delta_stored_j)

    @property
    def net_kwh_per_100km(self) -> float:
        return self.net_j / 3.6e6 / (self.distance_m / 1e5) if self.distance_m > 0 else math.nan


def energy_between(state: dict[str, np.ndarray], t_plant: np.ndarray, name: str,
                   t_start_s: float, t_end_s: float) -> EnergyBreakdown:
    """The breakdown between the /plant/state samples nearest to the two times."""
    i0 = int(np.argmin(np.abs(t_plant - t_start_s)))
    i1 = int(np.argmin(np.abs(t_plant - t_end_s)))
    return energy_from_rows(name, float(t_plant[i0]), {k: v[i0] for k, v in state.items()},
                            float(t_plant[i1]), {k: v[i1] for k, v in state.items()})


def energy_from_rows(name: str, t_start_s: float, start: Mapping[str, float], t_end_s: float,
                     end: Mapping[str, float]) -> EnergyBreakdown:
    """The breakdown between two /plant/state rows (channel: value) at the two times: each
    running integral's difference (a channel the bag lacks counts 0)."""
    def d(channel: str) -> float:
        return float(end[channel] - start[channel]) if channel in end else 0.0

    body = d('body_kinetic_energy_j')
    return EnergyBreakdown(
        name, float(t_start_s), float(t_end_s), d('distance_m'),
        d('terminal_energy_out_j'), d('terminal_energy_in_j'), d('chemical_energy_j'),
        d('external_work_j'), d('battery_loss_j'), d('copper_loss_j'), d('friction_loss_j'),
        d('tyre_loss_j'), d('brake_loss_j'), d('road_work_j'), d('grade_work_j'), body,
        d('kinetic_energy_j') - body + d('magnetic_energy_j') + d('dc_link_energy_j'),
        float(start['soc']), float(end['soc']),
        d('inverter_conduction_loss_j'), d('inverter_switching_loss_j'), d('iron_loss_j'))


def current_components(i_alpha, i_beta, psi_alpha, psi_beta, motor: dict
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(i_d, i_q, i_rd, i_rq) in A: one motor's stator and rotor current along and across its
    rotor flux at each sample of its stator current (A) and stator flux (Wb), for the motor's
    circuit ``motor`` (a plant parameter mapping: r_s_ohm, r_r_ohm, l_s_h, l_r_h, l_m_h);
    module docstring. A sample with no rotor flux (an unmagnetised machine) has no
    frame: its currents count as d-axis (magnetising)."""
    l_s, l_r, l_m = float(motor['l_s_h']), float(motor['l_r_h']), float(motor['l_m_h'])
    sigma_ls = l_s - l_m * l_m / l_r
    ia, ib = np.asarray(i_alpha, float), np.asarray(i_beta, float)
    pr_a = l_r / l_m * (np.asarray(psi_alpha, float) - sigma_ls * ia)
    pr_b = l_r / l_m * (np.asarray(psi_beta, float) - sigma_ls * ib)
    mag = np.hypot(pr_a, pr_b)
    ok = mag > 0.0
    ca = np.where(ok, pr_a / np.where(ok, mag, 1.0), 1.0)
    cb = np.where(ok, pr_b / np.where(ok, mag, 1.0), 0.0)
    i_d, i_q = ia * ca + ib * cb, ib * ca - ia * cb
    ira, irb = (pr_a - l_m * ia) / l_r, (pr_b - l_m * ib) / l_r
    return i_d, i_q, ira * ca + irb * cb, irb * ca - ira * cb


def copper_loss_split_j(t_s, i_alpha, i_beta, psi_alpha, psi_beta, motor: dict,
                        ts_s: float) -> tuple[float, float]:
    """(magnetising, torque-producing) copper loss (J) of one motor over the switching periods
    whose start and end are both among the samples (times ``t_s``, one motor's stator current
    and flux at each period's start; module docstring): each component's period mean square
    from its values at the period's ends."""
    comps = current_components(i_alpha, i_beta, psi_alpha, psi_beta, motor)
    t = np.asarray(t_s, float)
    pair = np.flatnonzero(np.abs(np.diff(t) - ts_s) < 1e-3 * ts_s)   # consecutive periods

    def mean_square(a):
        a0, a1 = a[pair], a[pair + 1]
        return (a0 * a0 + a0 * a1 + a1 * a1) / 3.0
    r_s, r_r = float(motor['r_s_ohm']), float(motor['r_r_ohm'])
    i_d, i_q, ir_d, ir_q = comps
    mag = 1.5 * (r_s * mean_square(i_d) + r_r * mean_square(ir_d))
    torque = 1.5 * (r_s * mean_square(i_q) + r_r * mean_square(ir_q))
    return float(np.sum(mag) * ts_s), float(np.sum(torque) * ts_s)


def road_load_work(time_s, speed_m_per_s, vehicle: dict, t_start_s: float = -math.inf,
                   t_end_s: float = math.inf) -> tuple[float, float, float]:
    """(net tractive work J, its positive part J, distance m) of a piecewise-linear trace
    between two times (segments wholly inside), flat road, no wind (module docstring).

    The positive part sums the segments whose mean tractive power is positive (a 1 Hz
    resolution of GTR 15's cycle energy demand)."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(speed_m_per_s, dtype=float)
    sel = (t[:-1] >= t_start_s - 1e-9) & (t[1:] <= t_end_s + 1e-9)
    dt = np.diff(t)[sel]
    v0, v1 = v[:-1][sel], v[1:][sel]
    m = float(vehicle['mass_kg'])
    aero = 0.5 * float(vehicle['air_density_kg_per_m3']) * float(vehicle['frontal_area_m2']) \
        * float(vehicle['drag_coefficient'])
    dist = dt * (v0 + v1) / 2
    w = (0.5 * m * (v1 ** 2 - v0 ** 2)
         + float(vehicle['rolling_resistance_coefficient']) * m * GRAVITY_M_PER_S2 * dist
         + aero * dt * (v0 ** 3 + v0 ** 2 * v1 + v0 * v1 ** 2 + v1 ** 3) / 4)
    return float(w.sum()), float(w[w > 0].sum()), float(dist.sum())


def gtr15_band(time_s, speed_m_per_s, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) speed limits in m/s at the instants ``t`` for the trace (module doc).

    The trace is piecewise linear, so its extremes over [t - 1 s, t + 1 s] are at the window's
    ends or at the trace's samples inside it."""
    ts = np.asarray(time_s, dtype=float)
    vs = np.asarray(speed_m_per_s, dtype=float)
    a, b = t - GTR15_TIME_S, t + GTR15_TIME_S
    va, vb = np.interp(a, ts, vs), np.interp(b, ts, vs)
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    j0 = np.searchsorted(ts, a, side='right')
    j1 = np.searchsorted(ts, b, side='left')
    for k in range(int(np.max(j1 - j0, initial=0))):
        j = np.minimum(j0 + k, len(ts) - 1)
        inside = j0 + k < j1
        lo = np.where(inside, np.minimum(lo, vs[j]), lo)
        hi = np.where(inside, np.maximum(hi, vs[j]), hi)
    tol = GTR15_SPEED_KM_PER_H * M_PER_S_PER_KM_PER_H
    return lo - tol, hi + tol


def excursions(t: np.ndarray, beyond_m_per_s: np.ndarray, dt_s: float
               ) -> list[tuple[float, float, float]]:
    """(start s, end s, largest excursion km/h) of each run of ``beyond > 0``."""
    out = []
    idx = np.flatnonzero(beyond_m_per_s > 0)
    if idx.size:
        breaks = np.flatnonzero(np.diff(idx) > 1)
        for a, b in zip(np.r_[idx[0], idx[breaks + 1]], np.r_[idx[breaks], idx[-1]]):
            out.append((float(t[a]), float(t[b] + dt_s),
                        float(np.max(beyond_m_per_s[a:b + 1]) * KM_PER_H_PER_M_PER_S)))
    return out

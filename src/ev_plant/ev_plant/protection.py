"""The inverters' protection (ev_plant.params.ProtectionParams): what trips an inverter and
what a trip records.

Three protections, each a threshold (0: off):

- per-leg overcurrent, the desaturation detector of a gate driver: the leg's instantaneous
  current |i_k| = |i_k,front + i_k,rear| (both motors of the side share each leg) above
  ``overcurrent_a``, checked at the end of every integration substep (:func:`check_substep`):
  a real detector answers within a few microseconds, the rig within one substep, and the
  current it records may exceed the threshold by one substep's rise;
- DC-link overvoltage: the capacitor's voltage above ``dc_overvoltage_v``, checked alike; it
  trips both inverters, which share the link;
- junction over-temperature: the hottest of an inverter's twelve device junctions above
  ``junction_limit_degc``, checked per control tick after the junctions' update
  (:func:`check_junctions`; the network advances per tick, ev_plant.power_thermal).

A trip is latched in the state (layout TRIP_*: the protection's code, the time, the value, the
leg) and opens all six switches of the inverter (GATES_OFF): from then on the plant ignores its
law's switch states, and its legs carry their currents through the freewheeling diodes
(ev_plant.inverter.open_inverter) until they die out. The law still runs and sees the trip in
its measurement (MS_TRIP). Whether the run goes on is the host's decision
(``on_trip``, :func:`trip_events`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ev_common.jit import jit, jit_inline
from ev_plant.inverter import phase_currents
from ev_plant.layout import (
    GATES_OFF,
    INVERTER_NAMES,
    PSI,
    TH_J,
    TRIP_CAUSE,
    TRIP_LEG,
    TRIP_NAMES,
    TRIP_OVERCURRENT,
    TRIP_OVERTEMPERATURE,
    TRIP_OVERVOLTAGE,
    TRIP_T,
    TRIP_VALUE,
    V_C,
    VP_PROT_BAND,
    VP_PROT_OC,
    VP_PROT_ON,
    VP_PROT_OT,
    VP_PROT_OV,
    VP_PROT_SUB,
)
from ev_plant.motor import currents
from ev_plant.params import MotorParams, ProtectionParams


def pack_protection(prot: ProtectionParams, h_s: float, motors: tuple[MotorParams, ...],
                    p: np.ndarray) -> None:
    """The protection's slots of the vehicle parameter vector (layout ``VP_PROT_*``), with the
    open legs' diode conduction band per volt of the bus, h' / min(sigma L_s) at the substep
    h' = h / ``substeps_when_tripped`` of a tripped inverter (ev_plant.inverter.open_leg)."""
    p[VP_PROT_ON] = 1.0 if prot.enabled else 0.0
    p[VP_PROT_OC] = prot.overcurrent_a
    p[VP_PROT_OV] = prot.dc_overvoltage_v
    p[VP_PROT_OT] = prot.junction_limit_degc
    p[VP_PROT_SUB] = prot.substeps_when_tripped
    sigma_ls = min(m.l_s_h - m.l_m_h ** 2 / m.l_r_h for m in motors)
    p[VP_PROT_BAND] = h_s / prot.substeps_when_tripped / sigma_ls


@jit_inline
def trip(x, inv, code, t, value, leg):
    """Latch inverter ``inv``'s trip (the first one counts) and open its switches."""
    if x[TRIP_CAUSE + inv] != 0.0:
        return
    x[TRIP_CAUSE + inv] = code
    x[TRIP_T + inv] = t
    x[TRIP_VALUE + inv] = value
    x[TRIP_LEG + inv] = leg
    x[GATES_OFF + inv] = 1.0


@jit
def check_substep(x, mp, vp, t):
    """The overcurrent and DC-link overvoltage protections at the end of a substep, at time
    ``t`` (s) (module docstring). Returns True when an inverter tripped now."""
    tripped = False
    oc = vp[VP_PROT_OC]
    if oc > 0.0:
        for inv in range(2):
            if x[TRIP_CAUSE + inv] != 0.0:
                continue
            i_al = 0.0
            i_be = 0.0
            for m in (inv, inv + 2):
                b = PSI + 4 * m
                isa, isb, _ira, _irb = currents(x[b], x[b + 1], x[b + 2], x[b + 3], mp[m])
                i_al += isa
                i_be += isb
            legs = phase_currents(i_al, i_be)
            peak = 0.0
            leg = 0
            for j in range(3):
                if abs(legs[j]) > peak:
                    peak = abs(legs[j])
                    leg = j
            if peak > oc:
                trip(x, inv, TRIP_OVERCURRENT, t, peak, leg)
                tripped = True
    ov = vp[VP_PROT_OV]
    if ov > 0.0 and x[V_C] > ov:
        for inv in range(2):
            if x[TRIP_CAUSE + inv] == 0.0:
                trip(x, inv, TRIP_OVERVOLTAGE, t, x[V_C], -1)
                tripped = True
    return tripped


@jit
def check_junctions(x, vp, t):
    """The junction over-temperature protection after a tick's thermal update, at time ``t``
    (s): the hottest device of each inverter against the limit. Returns True when an inverter
    tripped now."""
    limit = vp[VP_PROT_OT]
    if limit <= 0.0:
        return False
    tripped = False
    for inv in range(2):
        if x[TRIP_CAUSE + inv] != 0.0:
            continue
        hottest = x[TH_J + 12 * inv]
        leg = 0
        for k in range(12):
            if x[TH_J + 12 * inv + k] > hottest:
                hottest = x[TH_J + 12 * inv + k]
                leg = k // 4
        if hottest > limit:
            trip(x, inv, TRIP_OVERTEMPERATURE, t, hottest, leg)
            tripped = True
    return tripped


@dataclasses.dataclass(frozen=True)
class TripEvent:
    """One inverter's trip: which inverter, which protection (``overcurrent``,
    ``dc_overvoltage``, ``junction_overtemperature``), when (s), the value that tripped it (A,
    V or degC) and the leg (``a``, ``b``, ``c``; ``''`` for the DC link)."""

    inverter: str
    protection: str
    time_s: float
    value: float
    leg: str

    @property
    def unit(self) -> str:
        return {'overcurrent': 'A', 'dc_overvoltage': 'V'}.get(self.protection, 'degC')

    def __str__(self) -> str:
        where = f' leg {self.leg}' if self.leg else ''
        return (f'{self.inverter} inverter{where}: {self.protection} trip at '
                f't = {self.time_s:.6f} s ({self.value:.1f} {self.unit})')


def trip_events(codes, times, values, legs) -> tuple[TripEvent, ...]:
    """The trips of the two inverters (left, right) from their latched TRIP_* values (the
    state's slots, or the /plant/state trip_* channels of a bag's last row), in time order."""
    events = []
    for inv, name in enumerate(INVERTER_NAMES):
        code = int(round(float(codes[inv])))
        if code == 0:
            continue
        leg = int(round(float(legs[inv])))
        events.append(TripEvent(name, TRIP_NAMES[code], float(times[inv]), float(values[inv]),
                                'abc'[leg] if leg >= 0 else ''))
    return tuple(sorted(events, key=lambda e: e.time_s))

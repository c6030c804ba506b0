"""Analysis of a recorded run, from its bag only (never from in-memory arrays).

    python -m ev_rig.analyze out/paper_route_motor_only_dtc_pi.mcap

Definitions (docs/analysis.md has the reasoning):

- **Reference steps** are the ticks where a wheel's speed reference jumps by more than
  ``STEP_MIN_RAD_PER_S`` (a ramp moves by far less per tick). Each step's window runs to the
  next step or the end of the run.
- **Rise time**: 10 % to 90 % of the step, on the wheel speed (tick rate, linear between ticks).
- **Overshoot**: largest excursion beyond the new reference in the window, in % of the step.
- **Steady-state error**: mean |omega* - omega| / |omega*| over the last ``STEADY_WINDOW_S`` of
  each window (in %); the run's figure is the mean over all windows with a reference > 1 rad/s.
- **Torque ripple**: e_T = T - T* on every switching period (T from /plant/samples, T* the
  tick's command), in the steady windows where T* is not at the torque limit: RMS, peak to
  peak, the share of periods outside the +/- band and the largest excursion beyond it.
- **Flux ripple**: |psi_s| - psi* on the same periods: RMS and peak to peak; also the share of
  ticks the motor was master, and the estimator's flux error (law state vs plant truth).
- **Energy** from the battery at its terminals (drawn, returned, net), over the distance.
  Drawn and returned are metered per control tick, as a battery management system meters
  them: a tick whose net terminal energy is positive adds it to drawn, else to returned (so the
  DC-link ripple inside a switching period is not counted both ways).
- **Streaming**: the figures are folded over the run's segments in order
  (ev_rig.analysis.load.iter_run): sums, extremes, the open step window's last
  ``STEADY_WINDOW_S`` and crossings, the open saturation and excursion runs, the state rows
  nearest the phases' bounds; so a run of any length is analysed in bounded memory
  (:func:`analyze_stream`), and a whole run in memory is its one segment (:func:`analyze`).
- **Commutations**: switch-state changes of each inverter leg per second over the run (the
  plant counts them, in every recording profile); the *switching frequency* of a leg is half
  of that (one turn-on and one turn-off per cycle, as a PWM carrier frequency counts).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ev_common.bag import BagError
from ev_common.topics import SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_common.units import KM_PER_H_PER_M_PER_S
from ev_driver.profiles import SpeedTrace, load_profile
from ev_plant.protection import trip_events
from ev_rig.analysis.data import (
    JunctionFigures,
    MotorMetrics,
    RunData,
    RunMetrics,
    StepResponse,
)
from ev_rig.analysis.energy import (
    GTR15_SPEED_KM_PER_H,
    EnergyBreakdown,
    copper_loss_split_j,
    energy_from_rows,
    gtr15_band,
    road_load_work,
)
from ev_rig.analysis.load import (  # noqa: F401  (load_run, topic_arrays: named here too)
    HOLD_S,
    SEGMENT_S,
    iter_run,
    join_segments,
    load_run,
    topic_arrays,
)

STEP_MIN_RAD_PER_S = 0.5
#: Periods with |psi_s| below this fraction of the reference are an unmagnetised machine.
MAGNETISED_FRACTION = 0.5
STEADY_WINDOW_S = 0.5
#: A step counts for rise time and overshoot only if the speed was within this fraction of the
#: step of the old reference when it came.
SETTLED_FRACTION = 0.05
#: Periods this soon after a reference step are transients, not ripple.
TRANSIENT_S = 0.3
#: The paper's Table 3 (rise time s, overshoot %, steady-state error %) per speed controller.
PAPER_TABLE3 = {'PI': (0.044, 7.27, 0.07), 'FL': (0.0209, 1.56, 0.02),
                'ANN': (0.0356, 6.89, 0.07)}


#: Saturation intervals closer than this are one (a torque reference that leaves its limit
#: for a tick or two has not left saturation).
SATURATION_MERGE_S = 0.02
#: The plots' detail window (s): ripple and flux locus at switching-period resolution.
DETAIL_S = 0.04
#: Points of a whole-run line the overview plots keep at most (every k-th tick).
OVERVIEW_POINTS = 20000


class _Runs:
    """The runs of a per-tick mask over a run given piece by piece: (first, last) index,
    their times and the largest value of each; runs whose indices are at most ``gap`` apart
    are one."""

    def __init__(self, gap: int) -> None:
        self.gap = gap
        self.done: list[list] = []
        self._open: list | None = None      # [first idx, first t, last idx, last t, max]

    def add(self, idx: np.ndarray, t: np.ndarray, value: np.ndarray | None = None) -> None:
        if not idx.size:
            return
        value = np.zeros(idx.size) if value is None else value
        breaks = np.flatnonzero(np.diff(idx) > self.gap)
        starts = np.r_[0, breaks + 1]
        ends = np.r_[breaks, idx.size - 1]
        peaks = np.maximum.reduceat(value, starts)
        for s, e, p in zip(starts, ends, peaks):
            if self._open is not None and idx[s] - self._open[2] <= self.gap:
                o = self._open
                o[2], o[3], o[4] = idx[e], t[e], max(o[4], p)
                continue
            if self._open is not None:
                self.done.append(self._open)
            self._open = [idx[s], t[s], idx[e], t[e], p]

    def finish(self) -> list[list]:
        if self._open is not None:
            self.done.append(self._open)
            self._open = None
        return self.done


class _Moments:
    """Count, sum of squares, extremes and the share beyond a band of values given in
    pieces: the RMS, peak to peak and band figures of the whole."""

    def __init__(self) -> None:
        self.n = 0
        self.sq = 0.0
        self.lo = math.inf
        self.hi = -math.inf
        self.abs_max = 0.0
        self.beyond = 0

    def add(self, x: np.ndarray, band: float = math.inf) -> None:
        if not x.size:
            return
        self.n += x.size
        self.sq += float(np.sum(x * x))
        self.lo = min(self.lo, float(np.min(x)))
        self.hi = max(self.hi, float(np.max(x)))
        self.abs_max = max(self.abs_max, float(np.max(np.abs(x))))
        self.beyond += int(np.count_nonzero(np.abs(x) > band))

    def rms(self) -> float:
        return math.sqrt(self.sq / self.n) if self.n else math.nan

    def ptp(self) -> float:
        return self.hi - self.lo if self.n else math.nan


class _Crossing:
    """The first time a signal given in pieces crosses ``level`` (linear between samples;
    the first sample if it is already there), NaN if never."""

    def __init__(self, level: float, rising: bool) -> None:
        self.level, self.rising = level, rising
        self.t = math.nan
        self._prev: tuple[float, float] | None = None

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        if not t.size:
            return
        if math.isnan(self.t):
            above = y >= self.level if self.rising else y <= self.level
            idx = np.flatnonzero(above)
            if idx.size:
                i = int(idx[0])
                if i == 0 and self._prev is None:
                    self.t = float(t[0])
                else:
                    t0, y0 = (float(t[i - 1]), float(y[i - 1])) if i else self._prev
                    y1 = float(y[i])
                    frac = (self.level - y0) / (y1 - y0) if y1 != y0 else 0.0
                    self.t = float(t0 + frac * (float(t[i]) - t0))
        self._prev = (float(t[-1]), float(y[-1]))


class _Window:
    """A reference step's window, open from its first tick ``a`` (module docstring): its
    last STEADY_WINDOW_S of (reference, speed after the tick), and for a step after t_0 the
    crossings and the overshoot of the wheel speed from row a on."""

    def __init__(self, a: int, t_a: float, w0: float, w1: float, y_a: float,
                 steady_ticks: int) -> None:
        self.a, self.t_a, self.w0, self.w1 = a, t_a, w0, w1
        self.delta = w1 - w0
        self.tail_ticks = steady_ticks
        self.ref = np.zeros(0)
        self.speed = np.zeros(0)
        self.settled = a > 0 and abs(y_a - w0) <= SETTLED_FRACTION * abs(self.delta)
        rising = self.delta > 0
        self.c10 = _Crossing(w0 + 0.1 * self.delta, rising)
        self.c90 = _Crossing(w0 + 0.9 * self.delta, rising)
        self.over = -math.inf

    def ticks(self, ref: np.ndarray, speed_end: np.ndarray) -> None:
        self.ref = np.concatenate([self.ref, ref])[-self.tail_ticks:]
        self.speed = np.concatenate([self.speed, speed_end])[-self.tail_ticks:]

    def rows(self, t: np.ndarray, y: np.ndarray) -> None:
        if self.settled and t.size:
            self.c10.add(t, y)
            self.c90.add(t, y)
            self.over = max(self.over, float(np.max((y - self.w1) * np.sign(self.delta))))


class _WheelFold:
    """One motor's figures (MotorMetrics) over a run given segment by segment."""

    def __init__(self, wheel: str, fold: '_Fold') -> None:
        self.w, self.i = wheel, WHEEL_NAMES.index(wheel)
        self.side = next(s for s in SIDES if wheel in SIDE_WHEELS[s])
        self.k = SIDE_WHEELS[self.side].index(wheel)
        self.pos = ('front', 'rear')[self.k]
        self.f = fold
        self.window: _Window | None = None
        self.last_ref: float | None = None
        self.steps: list[StepResponse] = []
        self.errors: list[float] = []
        self.torque = _Moments()
        self.flux = _Moments()
        self.estimator = _Moments()
        self.psi_sum = 0.0
        self.master = [0, 0, False]             # ticks as master, ticks, a law without it
        self.saturated = 0
        self.sat_runs = _Runs(1 + int(round(SATURATION_MERGE_S / fold.tc)))
        self.copper = [0.0, 0.0]
        self.carry: np.ndarray | None = None    # the previous segment's last sample's values
        self.current_peak = -math.inf
        self.winding = [-math.inf, -math.inf, 0]    # peak winding, peak rotor, ticks above
        self.limited = [0, math.inf, math.nan]      # ticks limited, least derating, overrides

    def add(self, d: RunData, m: int, steady_rows: tuple) -> None:
        f, i, w = self.f, self.i, self.w
        ref = d.wheel_ref[:m, i]
        speed_end = d.wheel_speed[1:m + 1, i]
        tt, yy = d.t_plant[:m + 1], d.wheel_speed[:m + 1, i]
        diffs = np.abs(np.diff(ref))
        jumps = list(np.flatnonzero(diffs > STEP_MIN_RAD_PER_S) + 1)
        if m and self.last_ref is not None and abs(ref[0] - self.last_ref) > STEP_MIN_RAD_PER_S:
            jumps.insert(0, 0)
        if self.window is None and m:
            self.window = _Window(0, float(d.t_cmd[0]), math.nan, math.nan, math.nan,
                                  f.steady_ticks)
        steady = np.zeros(m, dtype=bool)
        bounds = [0, *jumps, m]
        for j, (p, q) in enumerate(zip(bounds[:-1], bounds[1:])):
            if j:       # a step at tick p: its row closes the open window and opens one
                self._close(d.tick0 + p, float(tt[p]), float(yy[p]))
                w0 = float(ref[p - 1]) if p else self.last_ref
                self.window = _Window(d.tick0 + p, float(d.t_cmd[p]), w0, float(ref[p]),
                                      float(yy[p]), f.steady_ticks)
            win = self.window
            win.ticks(ref[p:q], speed_end[p:q])
            win.rows(tt[p:q], yy[p:q])
            steady[p:q] = d.tick0 + np.arange(p, q) - win.a >= f.transient_ticks
        if m:
            self.last_ref = float(ref[-1])
        sat = np.abs(d.torque_ref[:m, i]) >= f.limit - 1e-9
        self.saturated += int(np.count_nonzero(sat))
        idx = np.flatnonzero(sat)
        self.sat_runs.add(idx + d.tick0, d.t_cmd[idx])
        steady &= ~sat
        law = d.law_state[self.side]
        if 'master' in law:
            self.master[0] += int(np.count_nonzero(law['master'][:m] == self.k))
        else:
            self.master[2] = True
        self.master[1] += m
        # the recorded periods of the segment's ticks
        rows, s_tick = steady_rows
        psi = d.sample(f'psi_s_wb_{w}')[rows]
        psi_ref_s = d.flux_ref[s_tick, i]
        # ripple is a property of a running drive: periods of an unmagnetised machine are
        # not ripple; the reference of each period's tick (a flux strategy moves it)
        mask = steady[s_tick] & (psi > MAGNETISED_FRACTION * psi_ref_s)
        torque = d.sample(f'torque_n_m_{w}')[rows]
        self.torque.add((torque - d.torque_ref[s_tick, i])[mask], f.band)
        e_psi = (psi - psi_ref_s)[mask]
        self.flux.add(e_psi)
        self.psi_sum += float(np.sum(psi[mask]))
        # the estimator's flux against the plant's at the end of each recorded tick
        last = np.r_[s_tick[1:] != s_tick[:-1], True] if s_tick.size else s_tick.astype(bool)
        est_tick = s_tick[last]
        psi_est = law.get(f'psi_wb_{self.pos}')
        if psi_est is not None:
            est_err = psi_est[est_tick] - psi[last]
            ok = steady[est_tick] & (psi[last] > MAGNETISED_FRACTION * d.flux_ref[est_tick, i])
            self.estimator.add(est_err[ok])
        cols = np.stack([d.sample('t_s')[rows]] + [d.sample(f'{c}_{w}')[rows] for c in (
            'i_s_alpha_a', 'i_s_beta_a', 'psi_s_alpha_wb', 'psi_s_beta_wb')])
        if cols.shape[1]:
            self.current_peak = max(self.current_peak, float(np.max(np.hypot(cols[1],
                                                                              cols[2]))))
            both = cols if self.carry is None else np.concatenate([self.carry, cols], axis=1)
            mag, trq = copper_loss_split_j(*both, f.motor[w], f.ts)
            self.copper[0] += mag
            self.copper[1] += trq
            self.carry = cols[:, -1:]
        st = d.state
        key = f'winding_temperature_degc_{w}'
        if key in st and m:
            t_w = st[key][1:m + 1]
            self.winding[0] = max(self.winding[0], float(np.max(t_w)))
            self.winding[1] = max(self.winding[1], float(np.max(
                st[f'rotor_temperature_degc_{w}'][1:m + 1])))
            self.winding[2] += int(np.count_nonzero(t_w > f.winding_limit))
        if m and f'torque_limit_n_m_{self.pos}' in law and f.current_limit > 0.0:
            lim = np.abs(d.torque_ref[:m, i]) > law[f'torque_limit_n_m_{self.pos}'][:m]
            self.limited[0] += int(np.count_nonzero(lim))
            self.limited[1] = min(self.limited[1], float(np.min(law[f'derating_{self.pos}'][:m])))
            self.limited[2] = float(law['current_overrides'][m - 1])

    def _close(self, b: int, t_b: float, y_b: float) -> None:
        """The open window ends before tick ``b`` (a step, or the run's end); row b is its
        last row."""
        win = self.window
        if win is None or b - win.a < 2:
            return
        win.rows(np.array([t_b]), np.array([y_b]))
        window_error = math.nan
        if np.all(np.abs(win.ref) > 1.0):
            window_error = float(np.mean(np.abs(win.ref - win.speed) / np.abs(win.ref)) * 100.0)
            self.errors.append(window_error)
        if win.a == 0:          # the stretch before the first step is not a step response
            return
        if win.settled:
            rise, over = win.c90.t - win.c10.t, max(0.0, win.over) / abs(win.delta) * 100.0
        else:   # a step taken before the speed had settled at the old reference
            rise = over = math.nan
        self.steps.append(StepResponse(self.w, win.t_a, win.w0, win.w1, rise, over,
                                       window_error))

    def finish(self, n: int, t_n: float, y_n: float) -> MotorMetrics:
        f = self.f
        self._close(n, t_n, y_n)
        tq, fl = self.torque, self.flux
        empty = tq.n == 0
        temps = {}
        if self.winding[0] > -math.inf:
            temps = {'winding_temperature_peak_degc': self.winding[0],
                     'rotor_temperature_peak_degc': self.winding[1],
                     'winding_above_limit_s': float(self.winding[2] * f.tc)}
        current = {}
        if self.current_peak > -math.inf:
            current['current_peak_a'] = self.current_peak
        if not math.isinf(self.limited[1]):
            current.update(torque_limited_s=float(self.limited[0] * f.tc),
                           derating_min=self.limited[1], current_overrides=self.limited[2])
        master = (math.nan if self.master[2] or not n else self.master[0] / self.master[1])
        return MotorMetrics(
            self.w, tuple(self.steps),
            float(np.mean(self.errors)) if self.errors else math.nan,
            tq.rms(), tq.ptp(), math.nan if empty else tq.beyond / tq.n,
            math.nan if empty else max(0.0, tq.abs_max - f.band),
            fl.rms(), fl.ptp(), self.psi_sum / fl.n if fl.n else math.nan, master,
            self.estimator.rms(),
            float(self.saturated * f.tc),
            tuple((float(r[1]), float(r[3] + f.tc)) for r in self.sat_runs.finish()),
            *self.copper, **temps, **current)


class _Fold:
    """A run's :class:`RunMetrics` from its segments (ev_rig.analysis.load.iter_run) in
    order, keeping per figure what the whole needs: sums, extremes, open windows and runs,
    the state rows nearest the phases' bounds; ``overview``: also every k-th tick for the
    plots (at most ~2 x OVERVIEW_POINTS)."""

    def __init__(self, meta: dict, path, overview: bool = False) -> None:
        self.meta, self.path = meta, path
        scen = meta.get('rig.scenario', {})
        self.ctl = ctl = meta.get('rig.inverter_controller', {})
        self.plant = plant = meta.get('rig.plant', {})
        self.band = float(ctl['dtc']['torque_band_n_m'])
        self.psi_ref = float(ctl['dtc']['flux_reference_wb'])
        self.limit = _speed_torque_limit_n_m(ctl, path)
        self.tc = float(plant['sim']['tc_s'])
        self.ts = float(plant['sim']['ts_s'])
        self.per = int(round(self.tc / self.ts))
        self.steady_ticks = max(1, int(round(STEADY_WINDOW_S / self.tc)))
        self.transient_ticks = int(round(TRANSIENT_S / self.tc))
        self.current_limit = float(ctl.get('dtc', {}).get('current_limit_a', 0.0))
        self.winding_limit = float(plant.get('motor_thermal', {}).get('winding_limit_degc',
                                                                       math.inf))
        self.motor = {w: motor_params(plant, w) for w in WHEEL_NAMES}
        self.radii = np.array(wheel_radii_m(plant))
        self.vehicle = plant.get('sim', {}).get('mechanics') == 'vehicle'
        self.route = scen.get('route', '')
        self.profile = load_profile(self.route) if self.route else None
        self.trace = self.profile if isinstance(self.profile, SpeedTrace) else None
        if self.trace is not None:
            self.band_kind = 'GTR 15: +/-2 km/h around the trace\'s extremes within +/-1 s'
        elif self.vehicle:
            self.band_kind = '+/-2 km/h around the reference'
        else:
            # a route's steps in motor_only mechanics test the speed loop (rise time,
            # overshoot); they are not a trace for a car to follow
            self.band_kind = ''
        self.phases = self.profile.phase_bounds() if self.profile is not None else ()
        targets = sorted({x for _name, a, b in self.phases for x in (a, b)})
        self.nearest = {x: (math.inf, None) for x in targets}
        th = plant.get('inverter_thermal', {})
        self.junction_limit = float(th.get('junction_limit_degc', math.inf))
        self.coupled = bool(th.get('coupled'))
        self.junctions: dict | None = None
        self.wheels = [_WheelFold(w, self) for w in WHEEL_NAMES]
        self.n = 0
        self.err_max = 0.0
        self.excursions = _Runs(1)
        self.brake_max = -math.inf
        self.first: dict | None = None
        self.final: dict = {}
        self.t_first = self.t_final = math.nan
        self.y_final = np.full(4, math.nan)
        self.t_last_tick = 0.0
        self.samples = 0
        #: the recorded sample windows: [last tick, first t_s, last t_s, demand sum, rows]
        self.windows: list[list] = []
        self.overview = _Overview() if overview else None

    def add(self, d: RunData) -> None:
        m = len(d.t_cmd)
        st = d.state

        def row(j: int) -> dict[str, float]:
            return {k: float(v[j]) for k, v in st.items()}
        if self.first is None:
            self.first = row(0)
            self.t_first = float(d.t_plant[0])
        # the state rows nearest the phases' bounds (the first of equals): rows k0..k1 - 1
        # here, the run's last row at the end
        for x, (dist, _row) in self.nearest.items():
            if m:
                j = int(np.argmin(np.abs(d.t_plant[:m] - x)))
                dj = abs(float(d.t_plant[j]) - x)
                if dj < dist:
                    self.nearest[x] = (dj, (float(d.t_plant[j]), row(j)))
        self.final = row(m)
        self.t_final = float(d.t_plant[m])
        self.y_final = d.wheel_speed[m].copy()
        if m:
            self.t_last_tick = float(d.t_cmd[-1])
        # the recorded periods of the segment's ticks (the last segment has those of ticks
        # never commanded too)
        s_all = d.sample_tick
        self.samples += s_all.size
        rows = s_all < m
        s_tick = s_all[rows]
        if s_all.size and m:
            # each recorded window's mean torque demand (fl) for the plots' detail
            self._window_demand(s_all + d.tick0, d.sample('t_s'),
                                np.abs(d.torque_ref[np.minimum(s_all, m - 1), 0]))
        for wf in self.wheels:
            wf.add(d, m, (rows, s_tick))
        if m:
            self.brake_max = max(self.brake_max, float(np.max(d.brake_torque[:m])))
            speed = (st['vx_m_per_s'] if self.vehicle
                     else (d.wheel_speed * self.radii).mean(axis=1))[1:m + 1]
            v_ref = d.driver['speed_reference_m_per_s'][:m]
            err = (speed - v_ref) * KM_PER_H_PER_M_PER_S
            self.err_max = max(self.err_max, float(np.max(np.abs(err))))
            t_end = d.t_plant[1:m + 1]
            beyond = None
            if self.trace is not None:
                lo, hi = gtr15_band(self.trace.time_s, self.trace.speed_m_per_s, t_end)
                beyond = np.maximum(speed - hi, lo - speed)
            elif self.vehicle:
                beyond = np.abs(speed - v_ref) - GTR15_SPEED_KM_PER_H / KM_PER_H_PER_M_PER_S
            if beyond is not None:
                idx = np.flatnonzero(beyond > 0)
                self.excursions.add(idx + d.tick0, t_end[idx], beyond[idx])
            self._junctions(st, m)
        if self.overview is not None:
            self.overview.add(d, m)
        self.n += m

    def _window_demand(self, ticks: np.ndarray, t_s: np.ndarray, demand: np.ndarray) -> None:
        """Per recorded sample window (consecutive ticks, across segments): its first and
        last sample's time and the sum and count of the fl torque demand of its rows."""
        breaks = np.flatnonzero(np.diff(ticks) > 1)
        starts = np.r_[0, breaks + 1]
        ends = np.r_[breaks + 1, ticks.size]
        for s, e in zip(starts, ends):
            total = float(np.sum(demand[s:e]))
            win = self.windows[-1] if self.windows else None
            if win is not None and ticks[s] - win[0] <= 1:
                win[0], win[2], win[3], win[4] = int(ticks[e - 1]), float(t_s[e - 1]), \
                    win[3] + total, win[4] + (e - s)
            else:
                self.windows.append([int(ticks[e - 1]), float(t_s[s]), float(t_s[e - 1]),
                                     total, e - s])

    def _junctions(self, st: dict, m: int) -> None:
        if not self.coupled or 'heatsink_temperature_degc_left' not in st:
            return
        if self.junctions is None:
            self.junctions = {(side, leg): [-math.inf, -math.inf, 0, -math.inf]
                              for side in SIDES for leg in 'abc'}
        for side in SIDES:
            hs = float(np.max(st[f'heatsink_temperature_degc_{side}'][1:m + 1]))
            for leg in 'abc':
                t_i = st[f'igbt_junction_temperature_degc_{side}_{leg}'][1:m + 1]
                t_d = st[f'diode_junction_temperature_degc_{side}_{leg}'][1:m + 1]
                acc = self.junctions[side, leg]
                acc[0] = max(acc[0], float(np.max(t_i)))
                acc[1] = max(acc[1], float(np.max(t_d)))
                acc[2] += int(np.count_nonzero(np.maximum(t_i, t_d) > self.junction_limit))
                acc[3] = max(acc[3], hs)

    def _row(self, x: float) -> tuple[float, dict]:
        """(time, channels) of the state row nearest ``x``, the first of equals (the run's
        last row included)."""
        dist, found = self.nearest.get(x, (math.inf, None))
        if found is None or abs(self.t_final - x) < dist:
            return self.t_final, self.final
        return found

    def _energy(self, name: str, a: float, b: float) -> EnergyBreakdown:
        return energy_from_rows(name, *self._row(a), *self._row(b))

    def detail_window(self, steps: list[float]) -> tuple[float, float]:
        """A DETAIL_S window for the ripple plots: in the recorded sample window of the
        highest mean torque demand when only some ticks' periods are recorded, else in the
        longest stretch between reference steps, three quarters into it."""
        if self.windows and self.samples < self.per * self.n:
            j = int(np.argmax([w[3] / w[4] for w in self.windows]))
            mid = 0.5 * (self.windows[j][1] + self.windows[j][2])
            return mid, mid + DETAIL_S
        bounds = [0.0, *sorted(set(steps)), self.t_last_tick]
        gaps = np.diff(bounds)
        j = int(np.argmax(gaps))
        mid = bounds[j] + 0.75 * gaps[j]
        return mid, mid + DETAIL_S

    def finish(self) -> tuple[RunMetrics, tuple[float, float], RunData | None]:
        """The run's metrics, the plots' detail window and (``overview``) the thinned run."""
        n, tc = self.n, self.tc
        motors = tuple(wf.finish(n, self.t_final, float(self.y_final[wf.i]))
                       for wf in self.wheels)
        end, t_last = self.final, self.t_final
        phase_energy = tuple(self._energy(name, a, min(b, t_last))
                             for name, a, b in self.phases if a < t_last)
        total = energy_from_rows('whole run', self.t_first, self.first, t_last, end)
        road_check = (math.nan, math.nan)
        if self.vehicle and self.trace is not None:
            w_trace, _pos, _dist = road_load_work(self.trace.time_s, self.trace.speed_m_per_s,
                                                  self.plant['vehicle'], 0.0, t_last)
            road_check = (total.tractive_j, w_trace)
        excursion_list = tuple((float(r[1]), float(r[3] + tc),
                                float(r[4] * KM_PER_H_PER_M_PER_S))
                               for r in self.excursions.finish()) if self.band_kind else ()
        span = t_last - self.t_first if n > 0 else 0.0
        comm = tuple(tuple(float((end[f'commutations_{side}_{leg}']
                                  - self.first[f'commutations_{side}_{leg}']) / span)
                           if f'commutations_{side}_{leg}' in end and span else math.nan
                           for leg in 'abc') for side in SIDES)
        junctions = ()
        if self.junctions is not None and n:
            junctions = tuple(JunctionFigures(side, leg, acc[0], acc[1], float(acc[2] * tc),
                                              acc[3])
                              for (side, leg), acc in self.junctions.items())
        trips = ()
        if 'trip_protection_left' in end:
            trips = trip_events(*[[end[f'trip_{f}_{side}'] for side in SIDES]
                                  for f in ('protection', 'time_s', 'value', 'leg')])
        ctl = self.ctl
        metrics = RunMetrics(
            str(self.path), str(self.route), str(self.plant.get('sim', {}).get('mechanics', '')),
            str(ctl.get('torque_controller', '')), str(ctl.get('speed_controller', '')),
            t_last, float(end['distance_m']), self.band, self.psi_ref, self.limit,
            float(self.plant['vehicle']['wheel_radius_m']), motors,
            float(end['terminal_energy_out_j']), float(end['terminal_energy_in_j']),
            float(end['terminal_energy_out_j'] - end['terminal_energy_in_j']),
            float(end['chemical_energy_j']), self.err_max if n else math.nan,
            excursion_list, self.band_kind, total, phase_energy, road_check,
            self.brake_max if n else 0.0, comm, str(ctl.get('flux', {}).get('strategy', 'rated')),
            self.current_limit, junctions, trips)
        zoom = self.detail_window([s.t_step_s for mm in motors for s in mm.steps])
        overview = self.overview.data() if self.overview is not None else None
        return metrics, zoom, overview


class _Overview:
    """Every k-th tick of a run given segment by segment, k doubling whenever more than
    2 x OVERVIEW_POINTS are kept: the whole-run lines of the plots, in bounded memory."""

    def __init__(self) -> None:
        self.k = 1
        self.parts: list[tuple[np.ndarray, RunData]] = []     # (the run's tick indices, ticks)
        self.kept = 0

    def add(self, d: RunData, m: int) -> None:
        ticks = d.tick0 + np.arange(m)
        sel = np.flatnonzero(ticks % self.k == 0)
        self.parts.append((ticks[sel], _pick(d, sel)))
        self.kept += sel.size
        if self.kept > 2 * OVERVIEW_POINTS:
            self.k *= 2
            self.parts = [(t[keep], _pick(p, keep)) for t, p in self.parts
                          for keep in [np.flatnonzero(t % self.k == 0)]]
            self.kept = sum(t.size for t, _p in self.parts)

    def data(self) -> RunData:
        return join_segments([p for _t, p in self.parts], rows_shared=False)


def _pick(d: RunData, sel: np.ndarray) -> RunData:
    """The ticks ``sel`` of a segment with their rows (the state at each tick's start),
    without samples."""
    return RunData(d.metadata, d.t_cmd[sel], {k: v[sel] for k, v in d.driver.items()},
                   d.wheel_ref[sel], d.t_plant[sel], d.wheel_speed[sel], d.wheel_torque[sel],
                   {k: v[sel] for k, v in d.state.items()}, d.torque_ref[sel], d.flux_ref[sel],
                   d.brake_torque[sel],
                   {s: {k: v[sel] for k, v in law.items()} for s, law in d.law_state.items()},
                   np.zeros((0, len(d.sample_fields))), d.sample_fields, np.zeros(0, np.int64),
                   d.tick0)


def analyze(path: str | Path, accept_incomplete: bool = False) -> tuple[RunMetrics, RunData]:
    """The metrics of the bag at ``path`` and its whole run in memory (load_run), whose
    ``detail_window_s`` is the plots' detail window."""
    d = load_run(path, accept_incomplete)
    fold = _Fold(d.metadata, path)
    fold.add(d)
    metrics, d.detail_window_s, _overview = fold.finish()
    return metrics, d


def analyze_stream(path: str | Path, accept_incomplete: bool = False,
                   segment_s: float = SEGMENT_S, overview: bool = True,
                   progress=None, hold_s: float = HOLD_S) -> tuple[RunMetrics, RunData | None]:
    """The metrics of the bag at ``path`` read segment by segment (iter_run), in memory
    bounded whatever the run's length; with ``overview`` also every k-th tick of the run for
    the plots (at most ~2 x OVERVIEW_POINTS ticks, ``detail_window_s`` set; its samples are
    read again by :func:`detail_data`). ``progress(t_s)``: called after each segment with the
    simulated time reached. ``segment_s``, ``hold_s``: ev_rig.analysis.load.iter_run's."""
    fold = None
    for seg in iter_run(path, accept_incomplete, segment_s, hold_s):
        if fold is None:
            fold = _Fold(seg.metadata, path, overview=overview)
        fold.add(seg)
        if progress is not None and len(seg.t_cmd):
            progress(float(seg.t_cmd[-1]))
    metrics, window, data = fold.finish()
    if data is not None:
        data.detail_window_s = window
    return metrics, data


def detail_data(path: str | Path, window_s: tuple[float, float], before_s: float = 0.1,
                accept_incomplete: bool = False) -> RunData:
    """The ticks of [window_s[0] - before_s, window_s[1]) at full resolution, samples
    included (the plots' detail), reading the bag only as far as the window's end."""
    t0, t1 = window_s[0] - before_s, window_s[1]
    parts = []
    for seg in iter_run(path, accept_incomplete, warn=False):
        if len(seg.t_cmd) and seg.t_cmd[-1] >= t0 and seg.t_cmd[0] < t1:
            parts.append(seg)
        if len(seg.t_cmd) and seg.t_cmd[-1] >= t1:
            break
    if not parts:
        raise BagError(f'{path}: no ticks in the detail window {t0:.3f}-{t1:.3f} s')
    return join_segments(parts)

def _speed_torque_limit_n_m(ctl: dict, path: str | Path) -> float:
    """The run's speed-controller torque limit: its section's (the rig's PI, FL, ANN), or
    what its plug-in says (ev_common.plugins) from the run's controller parameters."""
    section = ctl.get(f"speed_{ctl['speed_controller']}")
    if section is not None:
        return float(section['torque_limit_n_m'])
    from ev_common.config import ConfigError, from_mapping
    from ev_controllers.params import InverterControllerParams
    try:
        return from_mapping(InverterControllerParams, ctl).speed_torque_limit_n_m
    except ConfigError as exc:
        raise BagError(f'{path}: its speed controller {ctl["speed_controller"]!r} is a '
                       f'plug-in that is not installed here: {exc}') from None


def motor_params(plant: dict, wheel: str) -> dict:
    """The motor parameters of ``wheel`` from a bag's plant metadata: the shared motor's, with
    the wheel's overrides (``wheels.<wheel>.motor``, the values that are set)."""
    own = ((plant.get('wheels') or {}).get(wheel) or {}).get('motor') or {}
    return {**plant['motor'], **{k: v for k, v in own.items() if v is not None}}


def wheel_radii_m(plant: dict) -> tuple[float, float, float, float]:
    """Each wheel's rolling radius (m), fl fr rl rr, from a bag's plant metadata: the
    vehicle's, or a wheel's override (``wheels``, absent in bags from before it existed)."""
    wheels = plant.get('wheels') or {}
    shared = float(plant['vehicle']['wheel_radius_m'])
    return tuple(float((wheels.get(w) or {}).get('wheel_radius_m') or shared)
                 for w in WHEEL_NAMES)


def _mean(values) -> float:
    v = np.asarray([x for x in values if not math.isnan(x)])
    return float(v.mean()) if v.size else float('nan')


def _fmt(x: float, spec: str) -> str:
    return 'n/a' if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def report(m: RunMetrics) -> str:
    lines = [f'run: {m.bag}',
             f'  route {m.route}, mechanics {m.mechanics}, {m.torque_controller.upper()} + '
             f'{m.speed_controller.upper()}, {m.duration_s:.3f} s, distance {m.distance_m:.1f} m',
             '',
             'speed response (first rising reference step; paper Table 3 beside it)',
             '  motor  step at   rise time   overshoot   steady-state error',
             ]
    for mm in m.motors:
        s = m.headline_step(mm)
        if s is None:
            lines.append(f'  {mm.wheel:5s}  (no reference step)')
            continue
        lines.append(f'  {mm.wheel:5s}  {s.t_step_s:6.2f} s  {_fmt(s.rise_time_s, ".4f")} s  '
                     f'{_fmt(s.overshoot_percent, "7.2f")} %   '
                     f'{_fmt(mm.steady_state_error_percent, ".3f")} %')
    paper = PAPER_TABLE3.get(m.speed_controller.upper())
    if paper:
        lines.append(f'  paper ({m.speed_controller.upper()}):     {paper[0]:.4f} s  '
                     f'{paper[1]:7.2f} %   {paper[2]:.3f} %')
    lines += ['', 'all reference steps (mean over the four motors)',
              '  t (s)   from -> to (km/h, vehicle)   rise (s)   overshoot (%)']
    by_t: dict[float, list[StepResponse]] = {}
    for mm in m.motors:
        for s in mm.steps:
            by_t.setdefault(round(s.t_step_s, 6), []).append(s)
    r_w = m.wheel_radius_m
    for ts_, ss in sorted(by_t.items()):
        v_from = np.mean([s.from_rad_per_s for s in ss]) * r_w * KM_PER_H_PER_M_PER_S
        v_to = np.mean([s.to_rad_per_s for s in ss]) * r_w * KM_PER_H_PER_M_PER_S
        lines.append(f'  {ts_:6.2f}  {v_from:6.1f} -> {v_to:6.1f}'
                     f'             {_fmt(_mean(s.rise_time_s for s in ss), ".4f")}'
                     f'     {_fmt(_mean(s.overshoot_percent for s in ss), "6.2f")}')
    lines += ['', f'torque ripple on steady, unsaturated periods (band +/-{m.torque_band_n_m} N m)'
              + (f' and flux (reference {m.flux_reference_wb} Wb)' if m.flux_strategy == 'rated'
                 else f' and flux (against the tick\'s reference: {m.flux_strategy} strategy, at'
                      f' most {m.flux_reference_wb} Wb)'),
              '  motor  T rms    T p2p    outside band  beyond band  |psi| rms  |psi| p2p'
              '  master  estimator |psi| err']
    for mm in m.motors:
        lines.append(f'  {mm.wheel:5s}  {_fmt(mm.torque_ripple_rms_n_m, "6.2f")}  '
                     f'{_fmt(mm.torque_ripple_p2p_n_m, "7.2f")}  '
                     f'{_fmt(100 * mm.torque_outside_band_fraction, "8.1f")} %   '
                     f'{_fmt(mm.torque_max_beyond_band_n_m, "7.2f")} N m  '
                     f'{_fmt(mm.flux_ripple_rms_wb, "7.4f")}  '
                     f'{_fmt(mm.flux_ripple_p2p_wb, "7.4f")}'
                     f'  {_fmt(100 * mm.master_fraction, "5.1f")} %  '
                     f'{_fmt(mm.estimator_flux_error_rms_wb, "7.4f")} Wb')
    lines += ['', f'torque limit {m.torque_limit_n_m} N m: saturated time per motor']
    for mm in m.motors:
        iv = ', '.join(f'{a:.3f}-{b:.3f} s' for a, b in mm.saturation_intervals_s[:6])
        more = ' ...' if len(mm.saturation_intervals_s) > 6 else ''
        lines.append(f'  {mm.wheel:5s}  {mm.torque_saturated_s:6.3f} s  {iv}{more}')
    n_exc = len(m.vehicle_speed_excursions)
    if m.speed_band:
        lines += ['', f'speed tolerance ({m.speed_band}): {n_exc} excursion(s); largest '
                      f'|v - v*| {_fmt(m.vehicle_speed_error_max_km_per_h, ".2f")} km/h']
    for a, b, e in m.vehicle_speed_excursions[:8]:
        lines.append(f'  {a:8.3f} - {b:8.3f} s  up to {e:.2f} km/h beyond the band')
    if n_exc > 8:
        lines.append(f'  ... {n_exc - 8} more (metrics JSON has all)')
    if m.current_limit_a > 0.0:
        lines += ['', f'stator current and its limit ({m.current_limit_a:g} A per motor; '
                      'ev_controllers.dtc step 6)',
                  '  motor  peak |i_s| (A)  torque-limited (s)  least derating  vectors '
                  'overridden (its inverter)']
        for mm in m.motors:
            lines.append(f'  {mm.wheel:5s}  {_fmt(mm.current_peak_a, "14.1f")}  '
                         f'{_fmt(mm.torque_limited_s, "18.3f")}  '
                         f'{_fmt(mm.derating_min, "14.3f")}  '
                         f'{_fmt(mm.current_overrides, ".0f")}')
    elif any(math.isfinite(mm.current_peak_a) for mm in m.motors):
        lines += ['', 'peak stator current |i_s| (A, recorded periods; no current limit): '
                  + ', '.join(f'{mm.wheel} {_fmt(mm.current_peak_a, ".1f")}'
                              for mm in m.motors)]
    if m.trips:
        lines += ['', 'protection trips (ev_plant.protection; the inverter\'s gates off from '
                      'then on)'] + [f'  {e}' for e in m.trips]
    if m.junctions:
        lines += ['', 'inverter junctions (peak over the run; ev_plant.power_thermal)',
                  '  inverter leg  IGBT (C)  diode (C)  above the limit (s)  heatsink (C)']
        for j in m.junctions:
            lines.append(f'  {j.side:8s} {j.leg:3s} {j.igbt_peak_degc:8.1f}  '
                         f'{j.diode_peak_degc:9.1f}  {j.above_limit_s:19.3f}  '
                         f'{j.heatsink_peak_degc:12.1f}')
    if any(math.isfinite(mm.winding_temperature_peak_degc) for mm in m.motors):
        lines += ['', 'motor temperatures (thermal network; peak over the run)',
                  '  motor  winding (C)  rotor (C)  winding above its limit (s)']
        for mm in m.motors:
            lines.append(f'  {mm.wheel:5s}  {mm.winding_temperature_peak_degc:11.1f}  '
                         f'{mm.rotor_temperature_peak_degc:9.1f}  '
                         f'{mm.winding_above_limit_s:10.3f}')
    lines += ['', 'energy per phase (battery terminals; net kWh/100 km = (drawn - returned) / '
                  'distance)',
              '  phase          t (s)         km     drawn kWh  returned kWh  net kWh/100km  '
              'SOC end']
    for e in (*m.energy_by_phase, m.energy):
        lines.append(f'  {e.name:12s} {e.t_start_s:6.0f}-{e.t_end_s:6.0f}  '
                     f'{e.distance_m / 1e3:7.3f}  {e.drawn_j / 3.6e6:9.3f}  '
                     f'{e.returned_j / 3.6e6:11.3f}  {_fmt(e.net_kwh_per_100km, "12.2f")}  '
                     f'{100 * e.soc_end:6.2f} %')
    e = m.energy
    ref = max(e.chemical_j, 1e-9)
    lines += ['', 'energy balance over the run (kJ; share of the cells\' energy)',
              f'  cells (OCV x current)       {e.chemical_j / 1e3:10.2f}'
              + (f'   + external work {e.external_j / 1e3:.2f}' if e.external_j else '')]
    for label, value in (('battery resistance', e.battery_loss_j),
                         ('motor copper', e.copper_loss_j),
                         ('motor iron', e.iron_loss_j),
                         ('inverter conduction', e.inverter_conduction_loss_j),
                         ('inverter switching', e.inverter_switching_loss_j),
                         ('motor friction', e.friction_loss_j),
                         ('tyre slip', e.tyre_loss_j), ('friction brakes', e.brake_loss_j),
                         ('tractive work at the wheels', e.tractive_j),
                         ('  of it road load', e.road_work_j), ('  of it grade', e.grade_work_j),
                         ('  of it body kinetic', e.delta_body_kinetic_j),
                         ('stored (rotors, fields, DC link)', e.delta_stored_j)):
        lines.append(f'  {label:28s}{value / 1e3:10.2f}  {100 * value / ref:6.2f} %')
    lines.append(f'  residual                    {e.residual_j / 1e3:10.4f}  '
                 f'{100 * e.residual_j / ref:8.4f} %  (closes within 0.5 %: '
                 f'{"yes" if abs(e.residual_j) <= 0.005 * ref else "NO"})')
    sim_w, trace_w = m.tractive_check_j
    if not math.isnan(trace_w):
        lines.append(f'  tractive work vs closed-form road load of the trace: {sim_w / 1e3:.1f} '
                     f'vs {trace_w / 1e3:.1f} kJ ({100 * (sim_w / trace_w - 1):+.2f} %)')
    mag = sum(mm.copper_loss_magnetising_j for mm in m.motors)
    torque = sum(mm.copper_loss_torque_j for mm in m.motors)
    if mag + torque > 0.0:
        lines.append(f'  copper loss of the recorded switching periods by current component '
                     f'(rotor-flux frame): magnetising {100 * mag / (mag + torque):.1f} %, '
                     f'torque-producing {100 * torque / (mag + torque):.1f} % of '
                     f'{(mag + torque) / 1e3:.2f} kJ')
    lines.append(f'  battery terminals: drawn {m.energy_drawn_j / 3.6e3:.2f} Wh, returned '
                 f'{m.energy_returned_j / 3.6e3:.2f} Wh, net {m.energy_net_j / 3.6e3:.2f} Wh '
                 f'({_fmt(m.energy_net_kwh_per_100km, ".1f")} kWh/100 km); friction brakes '
                 f'peak {m.brake_torque_max_n_m:.0f} N m')
    lines += ['', 'commutations per second per leg (a / b / c) and the switching frequency '
              '(half of it, the mean of the legs)']
    for side, legs in zip(SIDES, m.commutations_per_s):
        lines.append(f'  {side:5s}  {" / ".join(_fmt(c, ".0f") for c in legs)}   '
                     f'f_sw {_fmt(m.switching_frequency_hz(side), ".0f")} Hz')
    return '\n'.join(lines)


def render(figures: dict) -> str:
    """A run's headline figures as a table (a published block, ev_rig.results), from its
    metrics (RunMetrics as JSON: ``<bag>.metrics.json``): per motor the first rising step's
    rise time and overshoot, the steady-state error, the torque and flux ripple, the
    estimator's flux error; then distance, energy and switching."""
    motors = figures['motors']

    def step(mm, key):
        rising = [x for x in mm['steps'] if x['to_rad_per_s'] > x['from_rad_per_s']]
        chosen = rising[0] if rising else (mm['steps'][0] if mm['steps'] else None)
        return math.nan if chosen is None else chosen[key]
    rows = [('first rising step (s)', lambda mm: step(mm, 't_step_s'), '.2f'),
            ('rise time 10-90 % (s)', lambda mm: step(mm, 'rise_time_s'), '.4f'),
            ('overshoot (%)', lambda mm: step(mm, 'overshoot_percent'), '.2f'),
            ('steady-state speed error (%)', lambda mm: mm['steady_state_error_percent'],
             '.3f'),
            ('torque ripple rms (N m)', lambda mm: mm['torque_ripple_rms_n_m'], '.2f'),
            ('periods outside the torque band (%)',
             lambda mm: 100 * mm['torque_outside_band_fraction'], '.1f'),
            ('flux ripple rms (Wb)', lambda mm: mm['flux_ripple_rms_wb'], '.4f'),
            ('estimator flux error rms (Wb)', lambda mm: mm['estimator_flux_error_rms_wb'],
             '.4f'),
            ('torque at its limit (s)', lambda mm: mm['torque_saturated_s'], '.3f')]
    lines = [f'{figures["route"]}, {figures["mechanics"]}, '
             f'{figures["torque_controller"].upper()} + {figures["speed_controller"].upper()}, '
             f'{figures["duration_s"]:.3f} s', '',
             '| quantity | ' + ' | '.join(mm['wheel'] for mm in motors) + ' |',
             '|---|' + '---:|' * len(motors)]
    for label, get, spec in rows:
        lines.append(f'| {label} | ' + ' | '.join(_fmt(get(mm), spec) for mm in motors) + ' |')
    legs = [c for side in figures['commutations_per_s'] for c in side]
    mag = sum(mm.get('copper_loss_magnetising_j', math.nan) for mm in motors)
    torque = sum(mm.get('copper_loss_torque_j', math.nan) for mm in motors)
    e = figures['energy']
    chem = max(e['chemical_j'], 1e-9)
    km = figures['distance_m'] / 1e3
    per_100km = figures['energy_net_j'] / 3.6e6 / (km / 100) if km > 0 else math.nan
    lines += ['', '| run | value |', '|---|---:|',
              f'| distance (m) | {figures["distance_m"]:.1f} |',
              f'| drawn / returned / net at the battery (Wh) | '
              f'{figures["energy_drawn_j"] / 3.6e3:.2f} / '
              f'{figures["energy_returned_j"] / 3.6e3:.2f} / '
              f'{figures["energy_net_j"] / 3.6e3:.2f} |',
              f'| net (kWh/100 km) | {_fmt(per_100km, ".2f")} |',
              f'| copper loss, share of the cells\' energy (%) | '
              f'{100 * e["copper_loss_j"] / chem:.1f} |',
              f'| of the copper loss, the magnetising current\'s (%) | '
              f'{_fmt(100 * mag / (mag + torque) if mag + torque > 0 else math.nan, ".1f")} |',
              f'| energy balance residual (%) | {100 * _residual_j(e) / chem:+.4f} |',
              f'| switching frequency, mean of the legs (kHz) | '
              f'{_fmt(0.5 * float(np.mean(legs)) / 1e3 if legs else math.nan, ".2f")} |',
              f'| largest vehicle speed error (km/h) | '
              f'{_fmt(figures["vehicle_speed_error_max_km_per_h"], ".2f")} |']
    return '\n'.join(lines)


def _residual_j(energy: dict) -> float:
    return EnergyBreakdown(**energy).residual_j

"""The analysis of a whole run as one array pass per metric, as it stood before the
streaming fold: the reference the fold (ev_rig.analysis.metrics) is tested against. It reads
the whole bag at once (ev_common.bag.read_topics) and orders the /plant/state rows by one sort
(ev_rig.analysis.load._state_rows); each metric is computed over the run's arrays."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ev_common.bag import BagError, read_topics
from ev_common.cdr import NS_PER_S
from ev_common.speed_loop import reference_at
from ev_common.topics import (
    BRAKE_CHANNELS,
    DIFFERENTIAL_TOPIC,
    DRIVER_TOPIC,
    PLANT_STATE_CHANNELS,
    PLANT_STATE_TOPIC,
    SAMPLES_TOPIC,
    SIDE_WHEELS,
    SIDES,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
)
from ev_common.units import KM_PER_H_PER_M_PER_S
from ev_driver.profiles import SpeedTrace, load_profile
from ev_plant.protection import trip_events
from ev_rig.analysis.data import JunctionFigures, MotorMetrics, RunData, RunMetrics, StepResponse
from ev_rig.analysis.energy import (
    GTR15_SPEED_KM_PER_H,
    copper_loss_split_j,
    energy_between,
    excursions,
    gtr15_band,
    road_load_work,
)
from ev_rig.analysis.load import (
    SAMPLE_NAMES,
    STATE_KEEP,
    _concat,
    _state_rows,
    run_decoders,
    run_metadata,
)
from ev_rig.analysis.metrics import (
    MAGNETISED_FRACTION,
    SETTLED_FRACTION,
    STEADY_WINDOW_S,
    STEP_MIN_RAD_PER_S,
    TRANSIENT_S,
    _speed_torque_limit_n_m,
    motor_params,
    wheel_radii_m,
)


def _channels(names: list[str], values: np.ndarray) -> dict[str, np.ndarray]:
    return {n: values[:, i] for i, n in enumerate(names)}


def load_run(path: str | Path, accept_incomplete: bool = False) -> RunData:
    """Decode a finished bag chunk by chunk (:func:`ev_common.bag.read_topics`): a 30 min run
    loads in seconds and keeps only the numbers the analysis needs. A bag whose recording is
    marked incomplete is refused (BagError naming what is missing) unless
    ``accept_incomplete``, which warns and takes what is there."""
    path = Path(path)
    meta = run_metadata(path, accept_incomplete)     # the checks, as the rig makes them
    state_keep = STATE_KEEP
    decoders = run_decoders()
    raw = read_topics(path, decoders)
    t_d, _f, names_d, pos_d = _concat(raw[DRIVER_TOPIC], DRIVER_TOPIC, path)
    t_r, _f, names_r, (vel_r, acc_r) = _concat(raw[DIFFERENTIAL_TOPIC], DIFFERENTIAL_TOPIC,
                                               path)
    t_w, _f, names_w, (vel_w, eff_w) = _concat(raw[WHEELS_TOPIC], WHEELS_TOPIC, path)
    names_s, pos_s = _state_rows(raw.pop(PLANT_STATE_TOPIC), state_keep, path)
    order_r = [names_r.index(w) for w in WHEEL_NAMES]
    order_w = [names_w.index(w) for w in WHEEL_NAMES]
    # the ticks the plant advanced: a graph may also have answered the final state (t_N)
    commands = {side: _concat(raw[command_topic(side)], command_topic(side), path)
                for side in SIDES}
    # the plant's state comes per vehicle period: an incomplete bag may end a period after its
    # last state row, and the analysis takes the ticks that have both
    n_plant = min(len(t_w), len(pos_s))
    t_w, vel_w, eff_w, pos_s = t_w[:n_plant], vel_w[:n_plant], eff_w[:n_plant], pos_s[:n_plant]
    n_cmd = min(n_plant - 1, *(len(c[0]) for c in commands.values()))
    torque_ref = np.zeros((n_cmd, 4))
    flux_ref = np.full((n_cmd, 4), float(
        meta.get('rig.inverter_controller', {}).get('dtc', {}).get('flux_reference_wb', np.nan)))
    brake = np.zeros((n_cmd, 4))
    law_state = {}
    for side in SIDES:
        t_c, _law, names_c, pos_c = commands[side]
        front, rear = (WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
        if 'flux_reference_wb' in names_c:
            flux_ref[:, front] = flux_ref[:, rear] = pos_c[:n_cmd,
                                                           names_c.index('flux_reference_wb')]
        torque_ref[:, front] = pos_c[:n_cmd, names_c.index('torque_reference_n_m_front')]
        torque_ref[:, rear] = pos_c[:n_cmd, names_c.index('torque_reference_n_m_rear')]
        if BRAKE_CHANNELS[0] in names_c:
            brake[:, front] = pos_c[:n_cmd, names_c.index(BRAKE_CHANNELS[0])]
            brake[:, rear] = pos_c[:n_cmd, names_c.index(BRAKE_CHANNELS[1])]
        # the law's state at each tick's end: /plant/state's <side>_ channels after t_0
        prefix = f'{side}_'
        law_state[side] = {n[len(prefix):]: pos_s[1:n_cmd + 1, i] for i, n in enumerate(names_s)
                           if n.startswith(prefix) and n not in PLANT_STATE_CHANNELS}
    parts = raw[SAMPLES_TOPIC]
    fields = list(SAMPLE_NAMES)
    samples = np.zeros((0, len(fields)))
    if parts:
        fields = parts[0][1][0][1][0].split(',')
        samples = np.concatenate([p[1][1] for p in parts])
    tc = float(meta['rig.plant']['sim']['tc_s'])
    t_col = samples[:, fields.index('t_s')] if samples.size else np.zeros(0)
    sample_tick = np.floor(t_col / tc + 1e-6).astype(np.int64)
    # the driver's and the differential's vehicle-rate values at each period's ticks: held, as
    # the plant holds them, but the speed references, which are ramps over the period as the
    # controllers follow them
    t_cmd = t_c[:n_cmd]
    i_d = np.searchsorted(t_d, t_cmd, side='right') - 1
    i_r = np.searchsorted(t_r, t_cmd, side='right') - 1
    if n_cmd and (i_d[0] < 0 or i_r[0] < 0):
        raise BagError(f'{path}: no {DRIVER_TOPIC} or {DIFFERENTIAL_TOPIC} at the first tick')
    ramp = reference_at.py_func
    driver = _channels(names_d, pos_d[i_d])
    driver['speed_reference_m_per_s'] = ramp(driver['speed_reference_m_per_s'],
                                             driver['speed_reference_rate_m_per_s2'],
                                             t_cmd - t_d[i_d])
    wheel_ref = ramp(vel_r[i_r], acc_r[i_r], (t_cmd - t_r[i_r])[:, None])[:, order_r]
    return RunData(meta, t_cmd / NS_PER_S, driver, wheel_ref, t_w / NS_PER_S, vel_w[:, order_w],
                   eff_w[:, order_w], _channels(names_s, pos_s), torque_ref, flux_ref, brake,
                   law_state,
                   samples, fields, sample_tick)


def _crossing(t: np.ndarray, y: np.ndarray, level: float, rising: bool) -> float:
    """First time y crosses ``level`` (linear between samples), NaN if never."""
    above = y >= level if rising else y <= level
    idx = np.flatnonzero(above)
    if idx.size == 0:
        return float('nan')
    i = idx[0]
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    frac = (level - y0) / (y1 - y0) if y1 != y0 else 0.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def step_windows(t: np.ndarray, ref: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) tick indices of each reference step's window."""
    jumps = np.flatnonzero(np.abs(np.diff(ref)) > STEP_MIN_RAD_PER_S) + 1
    bounds = list(jumps) + [len(ref)]
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]


def _intervals(t: np.ndarray, mask: np.ndarray, dt: float, merge_s: float = 0.02
               ) -> list[tuple[float, float]]:
    """[start, end) of the runs of ``mask``; runs closer than ``merge_s`` are one interval
    (a torque reference that leaves its limit for a tick or two has not left saturation)."""
    out = []
    idx = np.flatnonzero(mask)
    if idx.size:
        breaks = np.flatnonzero(np.diff(idx) > 1 + int(round(merge_s / dt)))
        starts = np.r_[idx[0], idx[breaks + 1]]
        ends = np.r_[idx[breaks], idx[-1]]
        out = [(float(t[a]), float(t[b] + dt)) for a, b in zip(starts, ends)]
    return out


def analyze(path: str | Path, accept_incomplete: bool = False) -> tuple[RunMetrics, RunData]:
    d = load_run(path, accept_incomplete)
    scen = d.metadata.get('rig.scenario', {})
    ctl = d.metadata.get('rig.inverter_controller', {})
    plant = d.metadata.get('rig.plant', {})
    band = float(ctl['dtc']['torque_band_n_m'])
    psi_ref = float(ctl['dtc']['flux_reference_wb'])
    limit = _speed_torque_limit_n_m(ctl, path)
    tc = float(plant['sim']['tc_s'])
    n = len(d.t_cmd)
    t = d.t_cmd
    speed_end = d.wheel_speed[1:n + 1]            # the speed after the tick
    # sample rows of the ticks analysed (a recording profile may keep only some ticks)
    rows = d.sample_tick < n
    s_tick = d.sample_tick[rows]
    master_by_wheel = {}
    psi_est_by_wheel = {}
    # a law without DTC's state layout (a plug-in's, an FMU's) has no master or flux
    # estimate: those metrics are NaN
    unknown = np.full(n, np.nan)
    for side in SIDES:
        law = d.law_state[side]
        for k, w in enumerate(SIDE_WHEELS[side]):
            pos = 'front' if k == 0 else 'rear'
            master_by_wheel[w] = (law['master'][:n] == k) if 'master' in law else unknown
            psi_est_by_wheel[w] = law.get(f'psi_wb_{pos}', unknown)[:n]
    # steady mask per tick: a held reference, well after its step, torque not at its limit
    motors = []
    for i, w in enumerate(WHEEL_NAMES):
        ref = d.wheel_ref[:n, i]
        steps = []
        errors = []
        steady_tick = np.zeros(n, dtype=bool)
        windows = step_windows(t[:n], ref)
        first = windows[0][0] if windows else n
        for a, b in [(0, first)] + windows:
            if b - a < 2:
                continue
            tail = max(a, b - int(round(STEADY_WINDOW_S / tc)))
            r_tail = ref[tail:b]
            window_error = float('nan')
            if np.all(np.abs(r_tail) > 1.0):
                window_error = float(np.mean(np.abs(r_tail - speed_end[tail:b, i])
                                             / np.abs(r_tail)) * 100.0)
                errors.append(window_error)
            steady_tick[a + min(int(round(TRANSIENT_S / tc)), b - a):b] = True
            if a == 0:          # the stretch before the first step is not a step response
                continue
            w0, w1 = ref[a - 1], ref[a]
            delta = w1 - w0
            tt = d.t_plant[a:b + 1]
            yy = d.wheel_speed[a:b + 1, i]
            rising = delta > 0
            # a step taken before the speed had settled at the old reference has no
            # meaningful rise time or overshoot (vehicle mode at the torque limit)
            settled = abs(yy[0] - w0) <= SETTLED_FRACTION * abs(delta)
            t10 = _crossing(tt, yy, w0 + 0.1 * delta, rising) if settled else float('nan')
            t90 = _crossing(tt, yy, w0 + 0.9 * delta, rising) if settled else float('nan')
            over = (max(0.0, float(np.max((yy - w1) * np.sign(delta))) / abs(delta) * 100.0)
                    if settled else float('nan'))
            steps.append(StepResponse(w, float(t[a]), float(w0), float(w1), t90 - t10, over,
                                      window_error))
        sat = np.abs(d.torque_ref[:n, i]) >= limit - 1e-9
        steady_tick &= ~sat
        psi = d.sample(f'psi_s_wb_{w}')[rows]
        # ripple is a property of a running drive: periods of an unmagnetised machine (the
        # DTC applies zero vectors at standstill with no torque demand) are not ripple
        # the reference of each period's tick: a flux strategy moves it
        psi_ref_s = d.flux_ref[s_tick, i]
        mask = steady_tick[s_tick] & (psi > MAGNETISED_FRACTION * psi_ref_s)
        torque = d.sample(f'torque_n_m_{w}')[rows]
        e_t = (torque - d.torque_ref[s_tick, i])[mask]
        e_psi = (psi - psi_ref_s)[mask]
        # the estimator's flux against the plant's at the end of each recorded tick
        last = np.r_[s_tick[1:] != s_tick[:-1], True] if s_tick.size else s_tick.astype(bool)
        est_tick = s_tick[last]
        est_err = psi_est_by_wheel[w][est_tick] - psi[last]
        est_ok = steady_tick[est_tick] & (psi[last] > MAGNETISED_FRACTION
                                          * d.flux_ref[est_tick, i])
        empty = e_t.size == 0
        cu_mag, cu_torque = copper_loss_split_j(
            d.sample('t_s')[rows], *(d.sample(f'{c}_{w}')[rows] for c in (
                'i_s_alpha_a', 'i_s_beta_a', 'psi_s_alpha_wb', 'psi_s_beta_wb')),
            motor_params(plant, w), float(plant['sim']['ts_s']))
        motors.append(MotorMetrics(
            w, tuple(steps), float(np.mean(errors)) if errors else float('nan'),
            float('nan') if empty else float(np.sqrt(np.mean(e_t ** 2))),
            float('nan') if empty else float(np.ptp(e_t)),
            float('nan') if empty else float(np.mean(np.abs(e_t) > band)),
            float('nan') if empty else float(max(0.0, np.max(np.abs(e_t)) - band)),
            float('nan') if empty else float(np.sqrt(np.mean(e_psi ** 2))),
            float('nan') if empty else float(np.ptp(e_psi)),
            float('nan') if empty else float(np.mean(psi[mask])),
            float(np.mean(master_by_wheel[w])) if n else float('nan'),
            float(np.sqrt(np.mean(est_err[est_ok] ** 2))) if est_ok.any() else float('nan'),
            float(np.sum(sat) * tc), tuple(_intervals(t[:n], sat, tc)), cu_mag, cu_torque,
            **_temperatures(d.state, w, plant, n, tc),
            **_current_figures(d, w, rows, n, tc)))
    st = d.state
    end = min(n, len(d.t_plant) - 1)
    vehicle = plant.get('sim', {}).get('mechanics') == 'vehicle'
    speed = _vehicle_speed(d, plant, vehicle)[1:n + 1]
    v_ref = d.driver['speed_reference_m_per_s'][:n]
    route = scen.get('route', '')
    profile = load_profile(route) if route else None
    trace = profile if isinstance(profile, SpeedTrace) else None
    err = (speed - v_ref) * KM_PER_H_PER_M_PER_S
    err_max = float(np.max(np.abs(err))) if n else float('nan')
    t_end = d.t_plant[1:n + 1]
    excursion_list = []
    if trace is not None:
        band_kind = 'GTR 15: +/-2 km/h around the trace\'s extremes within +/-1 s'
        lo, hi = gtr15_band(trace.time_s, trace.speed_m_per_s, t_end)
        beyond = np.maximum(speed - hi, lo - speed)
    elif vehicle:
        band_kind = '+/-2 km/h around the reference'
        beyond = np.abs(speed - v_ref) - GTR15_SPEED_KM_PER_H / KM_PER_H_PER_M_PER_S
    else:
        # a route's steps in motor_only mechanics test the speed loop (rise time, overshoot
        # above); they are not a trace for a car to follow
        band_kind = ''
        beyond = np.zeros(0)
    if n and beyond.size:
        excursion_list = excursions(t_end, beyond, tc)
    phases = profile.phase_bounds() if profile is not None else ()
    t_last = float(d.t_plant[end])
    phase_energy = tuple(energy_between(st, d.t_plant, name, a, min(b, t_last))
                         for name, a, b in phases if a < t_last)
    total = energy_between(st, d.t_plant, 'whole run', 0.0, t_last)
    road_check = (float('nan'), float('nan'))
    if vehicle and trace is not None:
        w_trace, _pos, _dist = road_load_work(trace.time_s, trace.speed_m_per_s,
                                              plant['vehicle'], 0.0, t_last)
        road_check = (total.tractive_j, w_trace)
    return RunMetrics(
        str(path), str(route), str(plant.get('sim', {}).get('mechanics', '')),
        str(ctl.get('torque_controller', '')), str(ctl.get('speed_controller', '')),
        float(d.t_plant[end]), float(st['distance_m'][end]), band,
        psi_ref, limit, float(plant['vehicle']['wheel_radius_m']), tuple(motors),
        float(st['terminal_energy_out_j'][end]),
        float(st['terminal_energy_in_j'][end]),
        float(st['terminal_energy_out_j'][end] - st['terminal_energy_in_j'][end]),
        float(st['chemical_energy_j'][end]), err_max, tuple(excursion_list), band_kind,
        total, phase_energy, road_check, float(np.max(d.brake_torque)) if n else 0.0,
        commutations_per_s(st, d.t_plant, end), str(ctl.get('flux', {}).get('strategy', 'rated')),
        float(ctl.get('dtc', {}).get('current_limit_a', 0.0)), _junctions(st, plant, n, tc),
        _trips(st, end)
    ), d


def _trips(st: dict, end: int) -> tuple:
    """The trips latched in the /plant/state trip_* channels by row ``end``."""
    if 'trip_protection_left' not in st:
        return ()
    fields = [[st[f'trip_{f}_{side}'][end] for side in SIDES]
              for f in ('protection', 'time_s', 'value', 'leg')]
    return trip_events(*fields)


def commutations_per_s(st: dict, t_plant: np.ndarray, end: int) -> tuple:
    """Per inverter and leg: the plant's commutation count over the run / its duration."""
    span = float(t_plant[end] - t_plant[0]) if end > 0 else 0.0
    out = []
    for side in SIDES:
        legs = []
        for leg in 'abc':
            count = st.get(f'commutations_{side}_{leg}')
            legs.append(float((count[end] - count[0]) / span) if count is not None and span
                        else math.nan)
        out.append(tuple(legs))
    return tuple(out)


def _vehicle_speed(d: RunData, plant: dict, vehicle: bool) -> np.ndarray:
    """The car's speed (m/s) per /plant/state sample: the body's in vehicle mode, the mean
    wheel surface speed in motor_only mode (no body there)."""
    if vehicle:
        return d.state['vx_m_per_s']
    return (d.wheel_speed * np.array(wheel_radii_m(plant))).mean(axis=1)


def _mean(values) -> float:
    v = np.asarray([x for x in values if not math.isnan(x)])
    return float(v.mean()) if v.size else float('nan')


def _temperatures(st: dict, wheel: str, plant: dict, n: int, tc: float) -> dict:
    """MotorMetrics' temperature fields of ``wheel`` over the first ``n`` ticks (empty where
    the bag has no temperature channels)."""
    key = f'winding_temperature_degc_{wheel}'
    if key not in st or n == 0:
        return {}
    t_w = st[key][1:n + 1]
    limit = float(plant.get('motor_thermal', {}).get('winding_limit_degc', math.inf))
    return {'winding_temperature_peak_degc': float(np.max(t_w)),
            'rotor_temperature_peak_degc': float(np.max(st[f'rotor_temperature_degc_{wheel}']
                                                        [1:n + 1])),
            'winding_above_limit_s': float(np.sum(t_w > limit) * tc)}


def _junctions(st: dict, plant: dict, n: int, tc: float) -> tuple[JunctionFigures, ...]:
    """Each leg's :class:`JunctionFigures` over the first ``n`` ticks, where the plant's
    junctions follow the losses (``inverter_thermal.coupled``) and the bag has them."""
    th = plant.get('inverter_thermal', {})
    if not th.get('coupled') or n == 0 or 'heatsink_temperature_degc_left' not in st:
        return ()
    limit = float(th.get('junction_limit_degc', math.inf))
    out = []
    for side in SIDES:
        hs = float(np.max(st[f'heatsink_temperature_degc_{side}'][1:n + 1]))
        for leg in 'abc':
            t_i = st[f'igbt_junction_temperature_degc_{side}_{leg}'][1:n + 1]
            t_d = st[f'diode_junction_temperature_degc_{side}_{leg}'][1:n + 1]
            out.append(JunctionFigures(side, leg, float(np.max(t_i)), float(np.max(t_d)),
                                       float(np.sum(np.maximum(t_i, t_d) > limit) * tc), hs))
    return tuple(out)


def _current_figures(d: 'RunData', wheel: str, rows: np.ndarray, n: int, tc: float) -> dict:
    """MotorMetrics' current fields of ``wheel``: its peak |i_s| over the recorded periods
    ``rows`` and, where its law records a current limit, the limit's figures over the first
    ``n`` ticks."""
    out = {}
    i_a = d.sample(f'i_s_alpha_a_{wheel}')[rows]
    if i_a.size:
        out['current_peak_a'] = float(np.max(np.hypot(i_a, d.sample(f'i_s_beta_a_{wheel}')
                                                      [rows])))
    side = next(s for s in SIDES if wheel in SIDE_WHEELS[s])
    pos = ('front', 'rear')[SIDE_WHEELS[side].index(wheel)]
    law = d.law_state[side]
    if n and f'torque_limit_n_m_{pos}' in law and \
            float(d.metadata.get('rig.inverter_controller', {}).get('dtc', {}).get(
                'current_limit_a', 0.0)) > 0.0:
        i = WHEEL_NAMES.index(wheel)
        limited = np.abs(d.torque_ref[:n, i]) > law[f'torque_limit_n_m_{pos}'][:n]
        out.update(torque_limited_s=float(np.sum(limited) * tc),
                   derating_min=float(np.min(law[f'derating_{pos}'][:n])),
                   current_overrides=float(law['current_overrides'][n - 1]))
    return out


def zoom_window(m: RunMetrics, d: RunData) -> tuple[float, float]:
    """A 40 ms window in the middle of the longest steady phase (for ripple plots), inside
    the recorded samples (a recording profile may keep only some windows)."""
    t = d.t_cmd
    sim = d.metadata['rig.plant']['sim']
    per = int(round(sim['tc_s'] / sim['ts_s']))
    if len(d.sample_tick) and len(d.sample_tick) < per * len(t):
        ts = d.sample('t_s')
        starts = np.r_[0, np.flatnonzero(np.diff(d.sample_tick) > 1) + 1]
        ends = np.r_[starts[1:], len(ts)]
        demand = [np.mean(np.abs(d.torque_ref[np.minimum(d.sample_tick[a:b], len(t) - 1), 0]))
                  for a, b in zip(starts, ends)]
        j = int(np.argmax(demand))
        mid = 0.5 * (ts[starts[j]] + ts[ends[j] - 1])
        return mid, mid + 0.04
    mid = t[len(t) // 2] if len(t) else 0.0
    steps = sorted({s.t_step_s for mm in m.motors for s in mm.steps})
    bounds = [0.0] + steps + [float(t[-1]) if len(t) else 0.0]
    if len(bounds) > 1:
        gaps = np.diff(bounds)
        j = int(np.argmax(gaps))
        mid = bounds[j] + 0.75 * gaps[j]
    return mid, mid + 0.04

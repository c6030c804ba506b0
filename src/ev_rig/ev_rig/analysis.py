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
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import yaml

from ev_common.bag import Bag, BagError, read_bag
from ev_common.cdr import NS_PER_S, decode_float64_multi_array, decode_joint_states
from ev_common.topics import (
    DIFFERENTIAL_TOPIC,
    DRIVER_TOPIC,
    PLANT_STATE_TOPIC,
    SAMPLES_TOPIC,
    SIDE_WHEELS,
    SIDES,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
    law_state_topic,
)

STEP_MIN_RAD_PER_S = 0.5
STEADY_WINDOW_S = 0.5
#: A step counts for rise time and overshoot only if the speed was within this fraction of the
#: step of the old reference when it came.
SETTLED_FRACTION = 0.05
#: Periods this soon after a reference step are transients, not ripple.
TRANSIENT_S = 0.3
#: The paper's Table 3 (PI speed controller with conventional DTC; FL and ANN for issue 5).
PAPER_TABLE3 = {'PI': (0.044, 7.27, 0.07), 'FL': (0.0209, 1.56, 0.02),
                'ANN': (0.0356, 6.89, 0.07)}
KM_PER_H = 3.6


@dataclasses.dataclass(frozen=True)
class StepResponse:
    wheel: str
    t_step_s: float
    from_rad_per_s: float
    to_rad_per_s: float
    rise_time_s: float
    overshoot_percent: float
    steady_state_error_percent: float


@dataclasses.dataclass(frozen=True)
class MotorMetrics:
    wheel: str
    steps: tuple[StepResponse, ...]
    steady_state_error_percent: float
    torque_ripple_rms_n_m: float
    torque_ripple_p2p_n_m: float
    torque_outside_band_fraction: float
    torque_max_beyond_band_n_m: float
    flux_ripple_rms_wb: float
    flux_ripple_p2p_wb: float
    flux_mean_wb: float
    master_fraction: float
    estimator_flux_error_rms_wb: float
    torque_saturated_s: float
    saturation_intervals_s: tuple[tuple[float, float], ...]


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    bag: str
    route: str
    mechanics: str
    torque_controller: str
    speed_controller: str
    duration_s: float
    distance_m: float
    torque_band_n_m: float
    flux_reference_wb: float
    torque_limit_n_m: float
    wheel_radius_m: float
    motors: tuple[MotorMetrics, ...]
    energy_drawn_j: float
    energy_returned_j: float
    energy_net_j: float
    energy_chemical_j: float
    vehicle_speed_error_max_km_per_h: float
    vehicle_speed_excursions: tuple[tuple[float, float, float], ...]

    @property
    def energy_net_kwh_per_100km(self) -> float:
        if self.distance_m <= 0:
            return float('nan')
        return self.energy_net_j / 3.6e6 / (self.distance_m / 1e5)

    def headline_step(self, m: MotorMetrics) -> StepResponse | None:
        """The first rising step: the nearest analogue of the paper's start-up response."""
        rising = [s for s in m.steps if s.to_rad_per_s > s.from_rad_per_s]
        return rising[0] if rising else (m.steps[0] if m.steps else None)

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=1)


@dataclasses.dataclass
class RunData:
    """The decoded topics of one bag (SI units, times in s)."""

    metadata: dict
    t_cmd: np.ndarray
    driver: dict[str, np.ndarray]
    wheel_ref: np.ndarray            # (ticks, 4) rad/s, fl fr rl rr
    t_plant: np.ndarray
    wheel_speed: np.ndarray          # (ticks + 1, 4)
    wheel_torque: np.ndarray
    state: dict[str, np.ndarray]
    torque_ref: np.ndarray           # (ticks, 4) N m
    law_state: dict[str, dict[str, np.ndarray]]
    samples: np.ndarray              # (periods, fields)
    sample_fields: list[str]

    def sample(self, name: str) -> np.ndarray:
        try:
            return self.samples[:, self.sample_fields.index(name)]
        except ValueError:
            raise BagError(f'samples have no field {name!r}') from None


def _channels(names: list[str], values: np.ndarray) -> dict[str, np.ndarray]:
    return {n: values[:, i] for i, n in enumerate(names)}


def load_run(bag: Bag) -> RunData:
    def js(topic: str):
        msgs = bag.topic(topic)
        return decode_joint_states([d for _t, d in msgs])

    meta = {k: yaml.safe_load(v['yaml']) for k, v in bag.metadata.items() if 'yaml' in v}
    t_d, _f, names_d, pos_d, _v, _e = js(DRIVER_TOPIC)
    t_r, _f, names_r, _p, vel_r, _e = js(DIFFERENTIAL_TOPIC)
    t_w, _f, names_w, _p, vel_w, eff_w = js(WHEELS_TOPIC)
    t_s, _f, names_s, pos_s, _v, _e = js(PLANT_STATE_TOPIC)
    order_r = [names_r.index(w) for w in WHEEL_NAMES]
    order_w = [names_w.index(w) for w in WHEEL_NAMES]
    # the ticks the plant advanced: a graph may also have answered the final state (t_N)
    n_cmd = min(len(t_d), len(t_r), len(t_w) - 1)
    torque_ref = np.zeros((n_cmd, 4))
    law_state = {}
    for side in SIDES:
        t_c, law, names_c, pos_c, _v, _e = js(command_topic(side))
        n_cmd = min(n_cmd, len(t_c))
        front, rear = (WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
        torque_ref = torque_ref[:n_cmd]
        torque_ref[:, front] = pos_c[:n_cmd, names_c.index('torque_reference_n_m_front')]
        torque_ref[:, rear] = pos_c[:n_cmd, names_c.index('torque_reference_n_m_rear')]
        _t, _law, names_l, pos_l, _v, _e = js(law_state_topic(side))
        law_state[side] = _channels(names_l, pos_l)
    rows = [decode_float64_multi_array(d) for _t, d in bag.topic(SAMPLES_TOPIC)]
    fields = rows[0][0][1][0].split(',')
    samples = np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, len(fields)))
    return RunData(meta, t_d[:n_cmd] / NS_PER_S, _channels(names_d, pos_d[:n_cmd]),
                   vel_r[:n_cmd][:, order_r], t_w / NS_PER_S, vel_w[:, order_w],
                   eff_w[:, order_w], _channels(names_s, pos_s), torque_ref, law_state,
                   samples, fields)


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


def analyze(path: str | Path) -> tuple[RunMetrics, RunData]:
    bag = read_bag(path)
    d = load_run(bag)
    scen = d.metadata.get('rig.scenario', {})
    ctl = d.metadata.get('rig.inverter_controller', {})
    plant = d.metadata.get('rig.plant', {})
    band = float(ctl['dtc']['torque_band_n_m'])
    psi_ref = float(ctl['dtc']['flux_reference_wb'])
    limit = float(ctl[f"speed_{ctl['speed_controller']}"]['torque_limit_n_m'])
    tc = float(plant['sim']['tc_s'])
    n = len(d.t_cmd)
    t = d.t_cmd
    speed_end = d.wheel_speed[1:n + 1]            # the speed after the tick
    per = d.samples.shape[0] // max(n, 1)
    if per * n != d.samples.shape[0]:
        n_full = d.samples.shape[0] // per if per else 0
        n = min(n, n_full)
    master_by_wheel = {}
    psi_est_by_wheel = {}
    for side in SIDES:
        for k, w in enumerate(SIDE_WHEELS[side]):
            pos = 'front' if k == 0 else 'rear'
            master_by_wheel[w] = d.law_state[side]['master'][:n] == k
            psi_est_by_wheel[w] = d.law_state[side][f'psi_wb_{pos}'][:n]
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
        mask = np.repeat(steady_tick, per)
        torque = d.sample(f'torque_n_m_{w}')[:n * per]
        e_t = (torque - np.repeat(d.torque_ref[:n, i], per))[mask]
        psi = d.sample(f'psi_s_wb_{w}')[:n * per]
        e_psi = (psi - psi_ref)[mask]
        psi_last = psi.reshape(n, per)[:, -1] if n else psi
        est_err = psi_est_by_wheel[w] - psi_last
        empty = e_t.size == 0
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
            float(np.sqrt(np.mean(est_err[steady_tick] ** 2))) if steady_tick.any()
            else float('nan'),
            float(np.sum(sat) * tc), tuple(_intervals(t[:n], sat, tc))))
    st = d.state
    end = -1
    v_ref = d.driver['speed_reference_m_per_s'][:n]
    excursions: list[tuple[float, float, float]] = []
    err_max = float('nan')
    if plant.get('sim', {}).get('mechanics') == 'vehicle':
        vx = st['vx_m_per_s'][1:n + 1]
        err = (vx - v_ref) * KM_PER_H
        err_max = float(np.max(np.abs(err))) if n else float('nan')
        for a, b in _intervals(t[:n], np.abs(err) > 2.0, tc):
            sel = (t[:n] >= a) & (t[:n] < b)
            excursions.append((a, b, float(np.max(np.abs(err[sel])))))
    route = scen.get('route', '')
    return RunMetrics(
        str(path), str(route), str(plant.get('sim', {}).get('mechanics', '')),
        str(ctl.get('torque_controller', '')), str(ctl.get('speed_controller', '')),
        float(d.t_plant[min(n, len(d.t_plant) - 1)]), float(st['distance_m'][end]), band,
        psi_ref, limit, float(plant['vehicle']['wheel_radius_m']), tuple(motors),
        float(st['terminal_energy_out_j'][end]),
        float(st['terminal_energy_in_j'][end]),
        float(st['terminal_energy_out_j'][end] - st['terminal_energy_in_j'][end]),
        float(st['chemical_energy_j'][end]), err_max, tuple(excursions)), d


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
        v_from = np.mean([s.from_rad_per_s for s in ss]) * r_w * KM_PER_H
        v_to = np.mean([s.to_rad_per_s for s in ss]) * r_w * KM_PER_H
        lines.append(f'  {ts_:6.2f}  {v_from:6.1f} -> {v_to:6.1f}'
                     f'             {_fmt(_mean(s.rise_time_s for s in ss), ".4f")}'
                     f'     {_fmt(_mean(s.overshoot_percent for s in ss), "6.2f")}')
    lines += ['', f'torque ripple on steady, unsaturated periods (band +/-{m.torque_band_n_m} N m)'
              f' and flux (reference {m.flux_reference_wb} Wb)',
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
    if m.mechanics == 'vehicle':
        lines += ['', f'vehicle speed vs reference: max error '
                      f'{_fmt(m.vehicle_speed_error_max_km_per_h, ".2f")} km/h; '
                      f'{len(m.vehicle_speed_excursions)} excursion(s) beyond +/-2 km/h']
        for a, b, e in m.vehicle_speed_excursions[:8]:
            lines.append(f'  {a:7.3f} - {b:7.3f} s  up to {e:.2f} km/h')
    lines += ['', 'battery energy at the terminals (instantaneous power: "returned" includes the '
                  'reverse flow within switching periods)',
              f'  drawn {m.energy_drawn_j / 1e3:.1f} kJ, returned {m.energy_returned_j / 1e3:.1f}'
              f' kJ, net {m.energy_net_j / 1e3:.1f} kJ = {m.energy_net_j / 3.6e3:.2f} Wh '
              f'({_fmt(m.energy_net_kwh_per_100km, ".1f")} kWh/100 km)']
    return '\n'.join(lines)


def analyze_and_report(path: str | Path, plots: bool = True) -> RunMetrics:
    metrics, data = analyze(path)
    print(report(metrics))
    path = Path(path)
    json_path = path.with_suffix('.metrics.json')
    json_path.write_text(metrics.to_json())
    print(f'\nmetrics: {json_path}')
    if plots:
        from ev_rig.plots import write_plots
        out = path.with_suffix('')
        files = write_plots(metrics, data, out)
        print(f'plots: {", ".join(str(f) for f in files)}')
    return metrics

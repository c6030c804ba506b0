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
- **Commutations**: switch-state changes of each inverter leg per second over the run (the
  plant counts them, in every recording profile); the *switching frequency* of a leg is half
  of that (one turn-on and one turn-off per cycle, as a PWM carrier frequency counts).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ev_common.bag import BagError, read_bag, read_metadata, read_topics, recording_problems
from ev_common.cdr import (
    NS_PER_S,
    decode_clock,
    decode_float64_multi_array,
    decode_float64_multi_arrays,
    decode_joint_states,
    decode_joint_trajectories,
)
from ev_common.config import safe_load
from ev_common.speed_loop import reference_at
from ev_common.topics import (
    BRAKE_CHANNELS,
    CLOCK,
    CONTRACT_VERSION,
    DIFFERENTIAL_TOPIC,
    DRIVER_TOPIC,
    JOINT_TRAJECTORY,
    MULTI_ARRAY,
    PLANT_STATE_CHANNELS,
    PLANT_STATE_TOPIC,
    SAMPLES_TOPIC,
    SIDE_WHEELS,
    SIDES,
    TOPIC_BY_NAME,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
    law_state_channels,
)
from ev_common.units import KM_PER_H_PER_M_PER_S
from ev_driver.profiles import SpeedTrace, load_profile
from ev_plant.layout import SAMPLE_FIELDS
from ev_plant.protection import trip_events
from ev_rig.analysis.data import (
    JunctionFigures,
    MotorMetrics,
    RunData,
    RunMetrics,
    StepResponse,
    TopicArrays,
)
from ev_rig.analysis.energy import (
    GTR15_SPEED_KM_PER_H,
    EnergyBreakdown,
    copper_loss_split_j,
    energy_between,
    excursions,
    gtr15_band,
    road_load_work,
)

SAMPLE_NAMES = tuple(n for n, _u in SAMPLE_FIELDS)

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


def _channels(names: list[str], values: np.ndarray) -> dict[str, np.ndarray]:
    return {n: values[:, i] for i, n in enumerate(names)}


#: Law-state channels the analysis and the trainer use (the rest are not kept in memory).
LAW_STATE_KEPT = ('master', 'psi_wb_front', 'psi_wb_rear', 'psi_alpha_wb_front',
                  'psi_beta_wb_front', 'psi_alpha_wb_rear', 'psi_beta_wb_rear',
                  'torque_n_m_front', 'torque_n_m_rear', 'vector', 'master_changes',
                  'master_dwell_periods', 'torque_conflicts', 'torque_limit_n_m_front',
                  'torque_limit_n_m_rear', 'derating_front', 'derating_rear',
                  'torque_limited_periods', 'current_overrides')


def _joint_states(keep: tuple[str, ...] | None = None, fields: str = 'position'):
    """A chunk decoder: (t_ns, frame_id, names, values) of a block of JointState messages,
    values the ``fields`` array(s) restricted to the channels in ``keep`` (all if None)."""
    def decode(block):
        t, frame, names, pos, vel, eff = decode_joint_states(block)
        if fields == 'position':
            if keep is None:
                return t, frame, names, pos
            idx = [names.index(k) for k in keep if k in names]
            return t, frame, [names[i] for i in idx], pos[:, idx]
        arrays = {'position': pos, 'velocity': vel, 'effort': eff}
        return t, frame, names, tuple(arrays[f] for f in fields.split('+'))
    return decode


def _trajectories(block):
    """A chunk decoder of one-point JointTrajectory messages: (t_ns, '', joint names,
    (velocities, accelerations))."""
    t, names, vel, acc = decode_joint_trajectories(block)
    return t, '', names, (vel, acc)


def _concat(parts: list, topic: str, path) -> tuple:
    """Join a topic's per-chunk decoded parts: (t_ns, frame, names, values...)."""
    if not parts:
        raise BagError(f'{path}: no topic {topic!r} in the bag')
    first = parts[0][1]
    t = np.concatenate([p[1][0] for p in parts])
    vals = first[3]
    if isinstance(vals, tuple):
        joined = tuple(np.concatenate([p[1][3][k] for p in parts]) for k in range(len(vals)))
    else:
        joined = np.concatenate([p[1][3] for p in parts])
    return t, first[1], first[2], joined


def topic_arrays(path: str | Path, topic: str) -> TopicArrays:
    """One topic of a finished bag as arrays (:class:`ev_rig.analysis.data.TopicArrays`), read
    chunk by chunk as the analysis reads its topics; any topic of the contract
    (ev_common.topics)."""
    path = Path(path)
    if topic not in TOPIC_BY_NAME:
        raise BagError(f'{path}: {topic!r} is not a topic of the contract; topics: '
                       f'{", ".join(TOPIC_BY_NAME)}')
    kind = TOPIC_BY_NAME[topic].type
    if not path.is_file():
        read_bag(path)              # the clear error (missing, or only a .partial)
    if kind == MULTI_ARRAY:
        parts = read_topics(path, {topic: _state_blocks(None)})[topic]
        labels = next((tuple(g[0][0]) for _t, g in parts if g), None)
        if labels is None:
            raise BagError(f'{path}: no topic {topic!r} in the bag')
        names, rows = _state_rows(parts, labels, path)
        return TopicArrays(topic, np.round(rows[:, 0] * 1e9).astype(np.int64), tuple(names),
                           {'data': rows})
    if kind == CLOCK:
        parts = read_topics(path, {topic: lambda block: [decode_clock(bytes(b))
                                                         for b in block]})[topic]
        t = np.array([x for _times, value in parts for x in value], dtype=np.int64)
        return TopicArrays(topic, t, (), {})
    if kind == JOINT_TRAJECTORY:
        t, _f, names, values = _concat(read_topics(path, {topic: _trajectories})[topic],
                                       topic, path)
        fields = dict(zip(('velocity', 'acceleration'), values))
    else:
        t, _f, names, values = _concat(read_topics(path, {topic: _joint_states(
            fields='position+velocity+effort')})[topic], topic, path)
        fields = {k: v for k, v in zip(('position', 'velocity', 'effort'), values)
                  if v.shape[1]}
    return TopicArrays(topic, t, tuple(names), fields)


def _state_blocks(keep: tuple[str, ...] | None):
    """A chunk decoder of /plant/state: (labels, rows) groups, one for a block of one length,
    one per message otherwise (the one-row state at t_0 shares a chunk with the periods'),
    each restricted to the channels in ``keep`` (all if None; copied: the chunk's bytes are
    not held)."""
    wanted = None if keep is None else set(keep)

    def decode(block) -> list[tuple[list[str], np.ndarray]]:
        groups = ([decode_float64_multi_arrays(block)] if isinstance(block, np.ndarray)
                  else [decode_float64_multi_array(b) for b in block])
        out = []
        for dims, data in groups:
            label = dims[1][0].split(',')
            cols = [i for i, name in enumerate(label) if wanted is None or name in wanted]
            out.append(([label[i] for i in cols], data[:, cols]))
        return out
    return decode


def _state_rows(parts: list, keep: tuple[str, ...], path) -> tuple[list[str], np.ndarray]:
    """The /plant/state rows of every message in time order, restricted to the channels in
    ``keep`` (column by name: messages of other columns, e.g. another law's, leave NaN).
    Consumes ``parts`` (emptied): each chunk's rows are released once copied into place, so
    the run's states are in memory about once (a 30 min run's are ~0.9 GB)."""
    groups = [g for _times, value in parts for g in value]
    parts.clear()
    if not groups:
        raise BagError(f'{path}: no topic {PLANT_STATE_TOPIC!r} in the bag')
    names = [k for k in keep if any(k in label for label, _rows in groups)]
    # a chunk's messages of one length come together (iter_topic_blocks): time order is
    # restored by placing each group's rows where the stable sort of the times puts them
    times = np.concatenate([rows[:, label.index(names[0])] if names[0] in label
                            else np.full(rows.shape[0], np.nan) for label, rows in groups])
    where = np.empty(times.size, np.int64)
    where[np.argsort(times, kind='stable')] = np.arange(times.size)
    out = np.empty((times.size, len(names)))
    start = 0
    for g, (label, rows) in enumerate(groups):
        k = rows.shape[0]
        at = where[start:start + k]
        if all(name in label for name in names):
            block = rows[:, [label.index(name) for name in names]]
        else:
            block = np.full((k, len(names)), np.nan)
            for j, name in enumerate(names):
                if name in label:
                    block[:, j] = rows[:, label.index(name)]
        if k and at[-1] - at[0] == k - 1 and np.all(np.diff(at) == 1):
            out[at[0]:at[0] + k] = block
        else:
            out[at] = block
        groups[g] = None
        start += k
    return names, out


def load_run(path: str | Path, accept_incomplete: bool = False) -> RunData:
    """Decode a finished bag chunk by chunk (:func:`ev_common.bag.read_topics`): a 30 min run
    loads in seconds and keeps only the numbers the analysis needs. A bag whose recording is
    marked incomplete is refused (BagError naming what is missing) unless
    ``accept_incomplete``, which warns and takes what is there."""
    path = Path(path)
    if not path.is_file():
        read_bag(path)              # the clear error (missing, or only a .partial)
    raw_meta = read_metadata(path)
    meta = {k: safe_load(v['yaml']) for k, v in raw_meta.items() if 'yaml' in v}
    version = meta.get('rig.contract', {}).get('version', 1)
    if version != CONTRACT_VERSION:
        raise BagError(f'{path}: written with topic contract v{version}; this rig reads '
                       f'v{CONTRACT_VERSION} (docs/topics.md): run it again to analyse it')
    problems = recording_problems(raw_meta)
    if problems and not accept_incomplete:
        raise BagError(f'{path}: the recording is incomplete: {"; ".join(problems)} (pass '
                       '--accept-incomplete to analyse what is there)')
    if problems:
        print(f'warning: {path}: analysing an incomplete recording: {"; ".join(problems)}',
              file=sys.stderr)
    cmd_keep = ('torque_reference_n_m_front', 'torque_reference_n_m_rear',
                'flux_reference_wb') + BRAKE_CHANNELS
    state_keep = ('t_s', *PLANT_STATE_CHANNELS, *(
        c for side in SIDES for c in law_state_channels(side, LAW_STATE_KEPT)))
    decoders = {
        DRIVER_TOPIC: _joint_states(),
        DIFFERENTIAL_TOPIC: _trajectories,
        WHEELS_TOPIC: _joint_states(fields='velocity+effort'),
        PLANT_STATE_TOPIC: _state_blocks(state_keep),
        SAMPLES_TOPIC: decode_float64_multi_arrays,
        **{command_topic(s): _joint_states(cmd_keep) for s in SIDES},
    }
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

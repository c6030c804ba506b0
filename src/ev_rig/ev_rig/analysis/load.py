"""Reading a recorded run for the analysis, from its bag only.

:func:`iter_run` reads a finished bag chunk by chunk (:func:`ev_common.bag.iter_topic_blocks`)
and hands out the run as consecutive segments of ticks, each a :class:`RunData` of its own:
memory holds one segment (``segment_s`` of simulated time) and the rows still waiting for the
other topics (``HOLD_S``), whatever the run's length. :func:`load_run` joins every segment
into one RunData (a whole run in memory: the studies, the tests, the plots of a short run).

Alignment, as the plant and the controllers exchange their topics (docs/topics.md): tick k is
the k-th command of each inverter and the k-th /plant/wheels and /plant/state rows (the state
at the tick's start; row k + 1 is its end); the driver's and the differential's vehicle-rate
messages are held from their stamp on, the speed references as ramps over their period
(ev_common.speed_loop.reference_at); a /plant/samples row belongs to the tick its ``t_s``
falls in. A segment of ticks [k0, k1) holds the plant rows k0..k1 (row k1, its last tick's
end, is also the next segment's first row) and its ticks' sample rows.
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Iterator

import numpy as np

from ev_common.bag import (
    BagError,
    iter_chunk_blocks,
    read_bag,
    read_metadata,
    read_topics,
    recording_problems,
)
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
from ev_plant.layout import SAMPLE_NAMES
from ev_rig.analysis.data import RunData, TopicArrays

#: Simulated seconds per segment of :func:`iter_run` (30 s of ticks: ~40 MB of numbers).
SEGMENT_S = 30.0
#: Simulated seconds of rows a segment waits for behind the slowest of the tick topics: a
#: graph's recorder writes in arrival order, and a topic's rows may come late by this much.
HOLD_S = 2.0

#: Law-state channels the analysis and the trainer use (the rest are not kept in memory).
LAW_STATE_KEPT = ('master', 'psi_wb_front', 'psi_wb_rear', 'psi_alpha_wb_front',
                  'psi_beta_wb_front', 'psi_alpha_wb_rear', 'psi_beta_wb_rear',
                  'torque_n_m_front', 'torque_n_m_rear', 'vector', 'master_changes',
                  'master_dwell_periods', 'torque_conflicts', 'torque_limit_n_m_front',
                  'torque_limit_n_m_rear', 'derating_front', 'derating_rear',
                  'torque_limited_periods', 'current_overrides')
CMD_KEEP = ('torque_reference_n_m_front', 'torque_reference_n_m_rear',
             'flux_reference_wb') + BRAKE_CHANNELS
STATE_KEEP = ('t_s', *PLANT_STATE_CHANNELS, *(
    c for side in SIDES for c in law_state_channels(side, LAW_STATE_KEPT)))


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
    Consumes ``parts`` (emptied): each chunk's rows are released once copied into place."""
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
        out[at] = _columns(label, rows, names)
        groups[g] = None
        start += k
    return names, out


def _columns(label: list[str], rows: np.ndarray, names: list[str]) -> np.ndarray:
    """``rows`` (columns ``label``) as the columns ``names``; a name not in ``label`` is NaN."""
    if all(name in label for name in names):
        return rows[:, [label.index(name) for name in names]]
    block = np.full((rows.shape[0], len(names)), np.nan)
    for j, name in enumerate(names):
        if name in label:
            block[:, j] = rows[:, label.index(name)]
    return block


def run_metadata(path: str | Path, accept_incomplete: bool = False, warn: bool = True) -> dict:
    """The bag's metadata records as values (YAML read), after the checks every analysis
    makes: the topic contract's version, and a recording marked incomplete refused
    (BagError naming what is missing) unless ``accept_incomplete``, which warns (``warn``:
    a second reading of the same bag need not)."""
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
    if problems and warn:
        print(f'warning: {path}: analysing an incomplete recording: {"; ".join(problems)}',
              file=sys.stderr)
    return meta


def run_decoders() -> dict:
    """The chunk decoders of the topics a run's analysis reads (read_topics takes them): the
    channels it keeps of each."""
    return {
        DRIVER_TOPIC: _joint_states(),
        DIFFERENTIAL_TOPIC: _trajectories,
        WHEELS_TOPIC: _joint_states(fields='velocity+effort'),
        PLANT_STATE_TOPIC: _state_blocks(STATE_KEEP),
        SAMPLES_TOPIC: decode_float64_multi_arrays,
        **{command_topic(s): _joint_states(CMD_KEEP) for s in SIDES},
    }


class _Queue:
    """One topic's decoded rows waiting to become part of a segment: column arrays, in the
    order they came (``ordered``: kept sorted by the first column, the /plant/state rows'
    t_s, which a graph's recorder may write out of order within ``hold_s``)."""

    def __init__(self, ordered: bool = False, hold_s: float = HOLD_S) -> None:
        self.hold_s = hold_s
        self.parts: list[tuple[np.ndarray, ...]] = []
        self.pending = 0
        self.taken = 0
        self._ordered = ordered
        self._last = -np.inf
        self._released = -np.inf        # the latest key handed out
        self._empty: tuple[np.ndarray, ...] = ()     # no rows, the columns' shapes

    @property
    def seen(self) -> int:
        return self.taken + self.pending

    def put(self, *columns: np.ndarray) -> None:
        n = len(columns[0])
        self._empty = tuple(c[:0] for c in columns)
        if not n:
            return
        self.parts.append(columns)
        self.pending += n
        if self._ordered:
            key = columns[0][:, 0]
            if key.min() < self._released:
                raise BagError(f'{PLANT_STATE_TOPIC} rows of t = {key.min():.6f} s were '
                               f'written more than {self.hold_s:g} s after later ones')
            if key.min() < self._last or np.any(np.diff(key) < 0):
                rows = self.joined()[0]
                self.parts = [(rows[np.argsort(rows[:, 0], kind='stable')],)]
            self._last = max(self._last, key.max())

    def joined(self) -> tuple[np.ndarray, ...]:
        if len(self.parts) > 1:
            self.parts = [tuple(np.concatenate(c) for c in zip(*self.parts))]
        return self.parts[0] if self.parts else self._empty

    def take(self, k: int, also: int = 0) -> tuple[np.ndarray, ...]:
        """The first ``k + also`` rows; the first ``k`` leave the queue."""
        cols = self.joined()
        out = tuple(c[:k + also] for c in cols)
        rest = tuple(c[k:] for c in cols)
        self.parts = [rest] if len(rest) and len(rest[0]) else []
        self.pending -= k
        self.taken += k
        if self._ordered and k:
            self._released = out[0][k - 1, 0]
        return out


@dataclasses.dataclass
class _Names:
    """The channel names of the topics, from their first messages."""

    driver: list[str] | None = None
    differential: list[str] | None = None
    wheels: list[str] | None = None
    commands: dict[str, list[str]] = dataclasses.field(default_factory=dict)
    state: list[str] | None = None
    samples: list[str] | None = None


def iter_run(path: str | Path, accept_incomplete: bool = False,
             segment_s: float = SEGMENT_S, hold_s: float = HOLD_S, warn: bool = True
             ) -> Iterator[RunData]:
    """The run of a finished bag as consecutive :class:`RunData` segments of ``segment_s``
    of ticks each (the last one shorter; module docstring), in bounded memory: a segment's
    ``tick0`` is the run's index of its first tick, its ``sample_tick`` indexes its own
    ``t_cmd``. The last segment also holds what lies beyond the last tick with a command (a
    graph's final state, samples of a tick never commanded). ``hold_s``: how far behind the
    other topics' rows a topic's may come (module docstring); a row later than that is a
    BagError that says so. The checks of :func:`run_metadata` first (``warn``: its)."""
    path = Path(path)
    meta = run_metadata(path, accept_incomplete, warn)
    if not segment_s > 0 or not hold_s >= 0:
        raise ValueError(f'segment_s must be > 0 s and hold_s >= 0 s, got {segment_s}, '
                         f'{hold_s}')
    tc = float(meta['rig.plant']['sim']['tc_s'])
    seg_ticks = max(1, int(round(segment_s / tc)))
    hold = int(round(hold_s / tc))
    flux_default = float(meta.get('rig.inverter_controller', {}).get('dtc', {}).get(
        'flux_reference_wb', np.nan))
    decoders = run_decoders()
    q = {topic: _Queue(topic == PLANT_STATE_TOPIC, hold_s) for topic in decoders}
    names = _Names()
    emitted = 0

    def put(topic: str, value) -> None:
        if topic == PLANT_STATE_TOPIC:
            rows = []
            for label, data in value:
                if names.state is None:
                    names.state = [k for k in STATE_KEEP if k in label]
                rows.append(_columns(label, data, names.state))
            q[topic].put(np.concatenate(rows))
        elif topic == SAMPLES_TOPIC:
            dims, data = value
            if names.samples is None:
                names.samples = dims[1][0].split(',')
            t = data[:, names.samples.index('t_s')]
            q[topic].put(np.floor(t / tc + 1e-6).astype(np.int64), data)
        elif topic == DIFFERENTIAL_TOPIC or topic == WHEELS_TOPIC:
            t, _f, n, (a, b) = value
            setattr(names, 'differential' if topic == DIFFERENTIAL_TOPIC else 'wheels', n)
            q[topic].put(t, a, b)
        else:
            t, _f, n, pos = value
            if topic == DRIVER_TOPIC:
                names.driver = n
            else:
                names.commands[topic] = n
            q[topic].put(t, pos)

    def ready() -> int:
        """The ticks whose every topic's rows are in."""
        plant = min(q[WHEELS_TOPIC].seen, q[PLANT_STATE_TOPIC].seen) - 1
        return min(plant, *(q[command_topic(s)].seen for s in SIDES))

    def segment(m: int, last: bool) -> RunData:
        nonlocal emitted
        k0 = emitted
        # rows k0..k1; the last segment takes every row left
        t_w, vel_w, eff_w = (q[WHEELS_TOPIC].take(q[WHEELS_TOPIC].pending) if last
                             else q[WHEELS_TOPIC].take(m, also=1))
        (pos_s,) = (q[PLANT_STATE_TOPIC].take(q[PLANT_STATE_TOPIC].pending) if last
                    else q[PLANT_STATE_TOPIC].take(m, also=1))
        n_rows = min(len(t_w), len(pos_s))
        t_w, vel_w, eff_w, pos_s = t_w[:n_rows], vel_w[:n_rows], eff_w[:n_rows], pos_s[:n_rows]
        cmds = {s: q[command_topic(s)].take(m) for s in SIDES}
        t_cmd = cmds[SIDES[-1]][0]
        tick, _rows = q[SAMPLES_TOPIC].joined() or (np.zeros(0, np.int64), None)
        if tick.size and tick[0] < k0:
            raise BagError(f'{path}: {SAMPLES_TOPIC} rows of tick {int(tick[0])} were '
                           f'written more than {hold_s:g} s after later ticks\' rows')
        n_samp = tick.size if last else int(np.searchsorted(tick, k0 + m, side='left'))
        if n_samp and not last and np.any(tick[n_samp:] < k0 + m):
            raise BagError(f'{path}: {SAMPLES_TOPIC} rows out of tick order near tick '
                           f'{k0 + m}')
        sample_tick, samples = (q[SAMPLES_TOPIC].take(n_samp) if n_samp
                                else (np.zeros(0, np.int64), None))
        fields = names.samples or list(SAMPLE_NAMES)
        if samples is None:
            samples = np.zeros((0, len(fields)))
        order_r = [names.differential.index(w) for w in WHEEL_NAMES]
        order_w = [names.wheels.index(w) for w in WHEEL_NAMES]
        torque_ref = np.zeros((m, 4))
        flux_ref = np.full((m, 4), flux_default)
        brake = np.zeros((m, 4))
        law_state = {}
        for side in SIDES:
            pos_c = cmds[side][1]
            names_c = names.commands[command_topic(side)]
            front, rear = (WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
            if 'flux_reference_wb' in names_c:
                flux_ref[:, front] = flux_ref[:, rear] = pos_c[:, names_c.index(
                    'flux_reference_wb')]
            torque_ref[:, front] = pos_c[:, names_c.index('torque_reference_n_m_front')]
            torque_ref[:, rear] = pos_c[:, names_c.index('torque_reference_n_m_rear')]
            if BRAKE_CHANNELS[0] in names_c:
                brake[:, front] = pos_c[:, names_c.index(BRAKE_CHANNELS[0])]
                brake[:, rear] = pos_c[:, names_c.index(BRAKE_CHANNELS[1])]
            # the law's state at each tick's end: /plant/state's <side>_ channels after t_0
            prefix = f'{side}_'
            law_state[side] = {n[len(prefix):]: pos_s[1:m + 1, i]
                               for i, n in enumerate(names.state)
                               if n.startswith(prefix) and n not in PLANT_STATE_CHANNELS}
        # the driver's and the differential's vehicle-rate values at each tick: held, as the
        # plant holds them, but the speed references, which are ramps over the period
        driver, wheel_ref = _held(q[DRIVER_TOPIC], q[DIFFERENTIAL_TOPIC], t_cmd, k0 == 0, path)
        wheel_ref = wheel_ref[:, order_r]
        emitted += m
        return RunData(meta, t_cmd / NS_PER_S, dict(zip(names.driver, driver.T)), wheel_ref,
                       t_w / NS_PER_S, vel_w[:, order_w], eff_w[:, order_w],
                       {n: pos_s[:, i] for i, n in enumerate(names.state)}, torque_ref,
                       flux_ref, brake, law_state, samples, fields, sample_tick - k0, k0)

    def _held(q_d: _Queue, q_r: _Queue, t_cmd: np.ndarray, first: bool, path
              ) -> tuple[np.ndarray, np.ndarray]:
        t_d, pos_d = q_d.joined() or (np.zeros(0, np.int64), np.zeros((0, 0)))
        t_r, vel_r, acc_r = q_r.joined() or (np.zeros(0, np.int64),) + (np.zeros((0, 4)),) * 2
        i_d = np.searchsorted(t_d, t_cmd, side='right') - 1
        i_r = np.searchsorted(t_r, t_cmd, side='right') - 1
        if t_cmd.size and (i_d[0] < 0 or i_r[0] < 0):
            raise BagError(f'{path}: no {DRIVER_TOPIC} or {DIFFERENTIAL_TOPIC} '
                           + ('at the first tick' if first else f'held at t = '
                              f'{t_cmd[0] / NS_PER_S:.6f} s'))
        ramp = reference_at.py_func
        driver = pos_d[i_d].copy()
        if names.driver and 'speed_reference_m_per_s' in names.driver:
            v, a = (names.driver.index(c) for c in ('speed_reference_m_per_s',
                                                     'speed_reference_rate_m_per_s2'))
            driver[:, v] = ramp(driver[:, v], driver[:, a], t_cmd - t_d[i_d])
        wheel_ref = ramp(vel_r[i_r], acc_r[i_r], (t_cmd - t_r[i_r])[:, None])
        if t_cmd.size:          # the message held at the last tick stays for the next one
            q_d.take(int(i_d[-1]))
            q_r.take(int(i_r[-1]))
        return driver, wheel_ref

    for blocks in iter_chunk_blocks(path, decoders):
        # a chunk's topics all in before any segment is cut (a chunk's samples may come
        # after its commands)
        for topic, _times, block in blocks:
            put(topic, decoders[topic](block))
        while ready() - hold - emitted >= seg_ticks:
            yield segment(seg_ticks, last=False)
    for topic in (DRIVER_TOPIC, DIFFERENTIAL_TOPIC, WHEELS_TOPIC, PLANT_STATE_TOPIC,
                  *(command_topic(s) for s in SIDES)):
        if not q[topic].seen:
            raise BagError(f'{path}: no topic {topic!r} in the bag')
    # the plant's state comes per vehicle period: an incomplete bag may end a period after
    # its last state row, and the analysis takes the ticks that have both
    yield segment(max(0, ready() - emitted), last=True)


def load_run(path: str | Path, accept_incomplete: bool = False) -> RunData:
    """The whole run of a finished bag in memory: :func:`iter_run`'s segments joined (the
    checks of :func:`run_metadata` first)."""
    return join_segments(list(iter_run(path, accept_incomplete)))


def join_segments(parts: list[RunData], rows_shared: bool = True) -> RunData:
    """Consecutive segments as one RunData from the first one's tick on (``rows_shared``: a
    segment's last plant row is the next one's first, as :func:`iter_run` gives them; else
    every segment has a row per tick). Consumes ``parts``: each field's arrays are released
    once joined, so the run is in memory about once."""
    if not parts:
        raise BagError('no segments to join')
    last = len(parts) - 1
    first = parts[0]
    k0 = first.tick0

    def ticks(get):
        return np.concatenate([get(p) for p in parts])

    def rows(get):
        return np.concatenate([get(p) if i == last or not rows_shared else get(p)[:-1]
                               for i, p in enumerate(parts)])

    fields = dict(
        t_cmd=ticks(lambda p: p.t_cmd),
        driver={k: ticks(lambda p: p.driver[k]) for k in first.driver},
        wheel_ref=ticks(lambda p: p.wheel_ref), t_plant=rows(lambda p: p.t_plant),
        wheel_speed=rows(lambda p: p.wheel_speed), wheel_torque=rows(lambda p: p.wheel_torque))
    for p in parts:
        p.driver = p.t_cmd = p.wheel_ref = p.t_plant = p.wheel_speed = p.wheel_torque = None
    fields['state'] = {}
    for k in first.state:
        fields['state'][k] = rows(lambda p: p.state[k])
        for p in parts:
            if p is not first:
                del p.state[k]
    fields.update(
        torque_ref=ticks(lambda p: p.torque_ref), flux_ref=ticks(lambda p: p.flux_ref),
        brake_torque=ticks(lambda p: p.brake_torque),
        law_state={side: {k: ticks(lambda p: p.law_state[side][k])
                          for k in first.law_state[side]} for side in SIDES},
        samples=ticks(lambda p: p.samples),
        sample_tick=ticks(lambda p: p.sample_tick + (p.tick0 - k0)))
    d = RunData(first.metadata, sample_fields=first.sample_fields, tick0=k0, **fields)
    parts.clear()
    return d

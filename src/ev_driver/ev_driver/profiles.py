"""What the driver follows: routes (phases with speed, steering, grade, surface) and 1 Hz speed
traces (drive cycles). Both give a :class:`Setpoint` for any time, in SI units, and the speed
reference's rate over a span of time (:func:`speed_rate_m_per_s2`).

A route is a YAML file (``data/paper_route.yaml`` documents the format); a trace is a CSV file
with a header ``time_s,<speed column>`` where the speed column is ``speed_kmh``,
``speed_km_per_h`` or ``speed_m_per_s``, one row per sample, time increasing. Between
samples the speed is interpolated linearly (the regulation's traces are defined as piecewise
linear between their 1 Hz points); two rows at the same time are a step (the first row ends the
segment before it, the second starts the one after); steering and grade are zero and the
surface is the default.

Surfaces are per wheel (fl, fr, rl, rr): a route phase gives one surface for all four wheels or
one per wheel (a mu-split), and a route's ``patches`` put given wheels on another surface for a
time window (a wheel crossing an ice patch), over whatever the phase says.
"""
from __future__ import annotations

import bisect
import csv
import dataclasses
import math
from pathlib import Path
from typing import Protocol

import yaml

from ev_common.config import ConfigError, from_mapping, read_yaml_mapping, require
from ev_common.topics import SURFACE_NAMES, WHEEL_NAMES
from ev_common.units import M_PER_S_PER_KM_PER_H

DATA_DIR = Path(__file__).resolve().parent / 'data'


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """The driver's demand at one instant."""

    speed_m_per_s: float
    steering_angle_rad: float
    grade_rad: float
    #: Index into SURFACE_NAMES of the surface under each wheel, fl fr rl rr.
    surface_indices: tuple[int, int, int, int]


class Profile(Protocol):
    name: str

    @property
    def duration_s(self) -> float: ...

    def setpoint(self, t_s: float) -> Setpoint: ...

    def reference_steps(self) -> list[tuple[float, float, float]]: ...


#: Steps closer than this to either end of a span are at its end, not inside it (s): below the
#: rig's 1 ns time resolution, above the rounding of a time in ns converted to seconds.
STEP_EDGE_S = 1e-9


def speed_rate_m_per_s2(profile: Profile, t_s: float, span_s: float) -> float:
    """The speed reference's rate over [t, t + span) (m/s2): the secant

        a = (v(t + span-) - v(t)) / span

    with v(t + span-) the speed just before t + span (a step there belongs to the next span),
    exact where the profile is linear over the span (a trace's segment, a route's ramp), so
    that v(t) + a (t' - t) follows the profile over the span. A span that holds a step of the
    speed (inside it, not at its start) has rate 0: it holds v(t), and the step lands at the
    next span's start, a step as it is. The driver sends it with each vehicle period's
    command; the electronic differential turns it into the wheels' reference rates."""
    if not span_s > 0.0:
        raise ValueError(f'speed rate: the span must be > 0 s, got {span_s!r}')
    t_end = t_s + span_s
    v_end = None
    for t_step, before, _after in profile.reference_steps():
        if t_s + STEP_EDGE_S < t_step < t_end - STEP_EDGE_S:
            return 0.0
        if abs(t_step - t_end) <= STEP_EDGE_S:
            v_end = before
    if v_end is None:
        v_end = profile.setpoint(t_end).speed_m_per_s
    return (v_end - profile.setpoint(t_s).speed_m_per_s) / span_s


@dataclasses.dataclass(frozen=True)
class RoutePhase:
    name: str
    t_end_s: float
    speed_km_per_h: float
    speed_ramp_s: float
    steering_angle_deg: float
    grade_percent: float
    #: Per wheel, fl fr rl rr (the route file gives one name for all or a mapping per wheel).
    surface: tuple[str, str, str, str]

    def __post_init__(self) -> None:
        require(self.speed_km_per_h >= 0.0, 'speed_km_per_h',
                f'must be >= 0, got {self.speed_km_per_h}')
        require(self.speed_ramp_s >= 0.0, 'speed_ramp_s', f'must be >= 0, got {self.speed_ramp_s}')
        require(abs(self.steering_angle_deg) < 45.0, 'steering_angle_deg',
                f'must be within +/-45 degrees, got {self.steering_angle_deg}')
        require(abs(self.grade_percent) <= 50.0, 'grade_percent',
                f'must be within +/-50 %, got {self.grade_percent}')
        _check_surfaces(self.surface, 'surface')


def _check_surfaces(names, where: str) -> None:
    for wheel, name in zip(WHEEL_NAMES, names):
        require(name in SURFACE_NAMES, where, f'unknown surface {name!r} for wheel {wheel}; '
                f'known: {", ".join(SURFACE_NAMES)}')


@dataclasses.dataclass(frozen=True)
class SurfacePatch:
    """``wheels`` run on ``surface`` from ``t_start_s`` to ``t_end_s`` ([start, end)), whatever
    the phase says: a patch of ice under one wheel, say."""

    wheels: tuple[str, ...]
    surface: str
    t_start_s: float
    t_end_s: float

    def __post_init__(self) -> None:
        require(len(self.wheels) > 0, 'wheels', 'a patch needs at least one wheel')
        for w in self.wheels:
            require(w in WHEEL_NAMES, 'wheels',
                    f'unknown wheel {w!r}; known: {", ".join(WHEEL_NAMES)}')
        require(len(set(self.wheels)) == len(self.wheels), 'wheels',
                f'a wheel is named twice: {list(self.wheels)}')
        _check_surfaces((self.surface,), 'surface')
        require(0.0 <= self.t_start_s < self.t_end_s, 't_end_s',
                f'need 0 <= t_start_s < t_end_s, got [{self.t_start_s}, {self.t_end_s})')

    def covers(self, t_s: float) -> bool:
        return self.t_start_s <= t_s < self.t_end_s


@dataclasses.dataclass(frozen=True)
class Route:
    """Phases in time order (see data/paper_route.yaml for the semantics)."""

    name: str
    description: str
    phases: tuple[RoutePhase, ...]
    patches: tuple[SurfacePatch, ...] = ()

    def __post_init__(self) -> None:
        require(len(self.phases) > 0, 'phases', 'a route needs at least one phase')
        # derived once from the frozen phases (they cannot change, so these cannot go stale)
        object.__setattr__(self, '_ends', tuple(ph.t_end_s for ph in self.phases))
        object.__setattr__(self, '_starts', (0.0,) + self._ends[:-1])
        object.__setattr__(self, '_steps', self._find_steps())
        t_prev = 0.0
        for i, ph in enumerate(self.phases):
            require(ph.t_end_s > t_prev, f'phases[{i}].t_end_s',
                    f'time must increase: phase {ph.name!r} ends at {ph.t_end_s} s, not after '
                    f'the previous end {t_prev} s')
            require(ph.speed_ramp_s <= ph.t_end_s - t_prev + 1e-12, f'phases[{i}].speed_ramp_s',
                    f'ramp of {ph.speed_ramp_s} s is longer than phase {ph.name!r} '
                    f'({ph.t_end_s - t_prev} s)')
            t_prev = ph.t_end_s
        for i, patch in enumerate(self.patches):
            require(patch.t_end_s <= t_prev, f'patches[{i}].t_end_s',
                    f'the patch [{patch.t_start_s}, {patch.t_end_s}) s ends after the route '
                    f'({t_prev} s)')

    @property
    def duration_s(self) -> float:
        return self.phases[-1].t_end_s

    @property
    def phase_starts_s(self) -> tuple[float, ...]:
        return self._starts

    def phase_bounds(self) -> tuple[tuple[str, float, float], ...]:
        """(name, start s, end s) of each phase."""
        return tuple((ph.name, a, ph.t_end_s) for ph, a in zip(self.phases, self._starts))

    def phase_at(self, t_s: float) -> int:
        """Index of the phase that holds time t (phase i holds [start_i, end_i))."""
        return min(bisect.bisect_right(self._ends, t_s), len(self.phases) - 1)

    def setpoint(self, t_s: float) -> Setpoint:
        i = self.phase_at(t_s)
        ph = self.phases[i]
        start = self.phase_starts_s[i]
        v_prev = self.phases[i - 1].speed_km_per_h if i > 0 else 0.0
        if ph.speed_ramp_s > 0.0 and t_s < start + ph.speed_ramp_s:
            frac = max(t_s - start, 0.0) / ph.speed_ramp_s
            v = v_prev + (ph.speed_km_per_h - v_prev) * frac
        else:
            v = ph.speed_km_per_h
        surfaces = list(ph.surface)
        for patch in self.patches:
            if patch.covers(t_s):
                for w in patch.wheels:
                    surfaces[WHEEL_NAMES.index(w)] = patch.surface
        return Setpoint(v * M_PER_S_PER_KM_PER_H, math.radians(ph.steering_angle_deg),
                        math.atan(ph.grade_percent / 100.0),
                        tuple(SURFACE_NAMES.index(s) for s in surfaces))

    def reference_steps(self) -> list[tuple[float, float, float]]:
        """(time, speed before, speed after) in s and m/s of every step change of the speed."""
        return list(self._steps)

    def _find_steps(self) -> tuple[tuple[float, float, float], ...]:
        steps = []
        for i, ph in enumerate(self.phases):
            v_prev = self.phases[i - 1].speed_km_per_h if i > 0 else 0.0
            if ph.speed_ramp_s == 0.0 and ph.speed_km_per_h != v_prev:
                steps.append((self._starts[i], v_prev * M_PER_S_PER_KM_PER_H,
                              ph.speed_km_per_h * M_PER_S_PER_KM_PER_H))
        return tuple(steps)


@dataclasses.dataclass(frozen=True)
class SpeedTrace:
    """A sampled speed trace, linear between samples, zero steering and grade. ``phases``:
    (name, start s, end s) of the cycle's phases (data/phases.yaml), one phase if unknown."""

    name: str
    time_s: tuple[float, ...]
    speed_m_per_s: tuple[float, ...]
    phases: tuple[tuple[str, float, float], ...] = ()

    @property
    def duration_s(self) -> float:
        return self.time_s[-1]

    def phase_bounds(self) -> tuple[tuple[str, float, float], ...]:
        return self.phases or ((self.name, self.time_s[0], self.time_s[-1]),)

    def setpoint(self, t_s: float) -> Setpoint:
        ts, vs = self.time_s, self.speed_m_per_s
        if t_s <= ts[0]:
            v = vs[0]
        elif t_s >= ts[-1]:
            v = vs[-1]
        else:
            j = bisect.bisect_right(ts, t_s) - 1
            v = vs[j] + (vs[j + 1] - vs[j]) * (t_s - ts[j]) / (ts[j + 1] - ts[j])
        return Setpoint(v, 0.0, 0.0, (0, 0, 0, 0))

    def __post_init__(self) -> None:
        ts, vs = self.time_s, self.speed_m_per_s
        # derived once from the frozen samples (they cannot change, so this cannot go stale)
        object.__setattr__(self, '_steps', tuple(
            (ts[j], vs[j], vs[j + 1]) for j in range(len(ts) - 1) if ts[j + 1] == ts[j]))

    def reference_steps(self) -> list[tuple[float, float, float]]:
        """(time, speed before, speed after) of each step (two samples at one time)."""
        return list(self._steps)


class ProfileError(ConfigError):
    """A route or trace file is missing or malformed."""


def load_route(path: str | Path) -> Route:
    path = Path(path)
    doc = read_yaml_mapping(path, 'name, description, phases (and patches)', ProfileError)
    try:
        unknown = sorted(set(doc) - {'name', 'description', 'phases', 'patches'})
        if unknown:
            raise ConfigError(f'unknown key {unknown[0]!r}; valid keys: description, name, '
                              f'patches, phases')
        phases = doc.get('phases')
        if not isinstance(phases, list):
            raise ConfigError('phases: expected a list of phases')
        for i, ph in enumerate(phases):
            if not isinstance(ph, dict):
                raise ConfigError(f'phases[{i}]: expected a mapping, got {ph!r}')
        patches = doc.get('patches', [])
        if not isinstance(patches, list) or not all(isinstance(p, dict) for p in patches):
            raise ConfigError('patches: expected a list of mappings (wheels, surface, '
                              't_start_s, t_end_s)')
        return Route(name=str(doc.get('name', path.stem)),
                     description=str(doc.get('description', '')),
                     phases=tuple(from_mapping(RoutePhase, _per_wheel_surface(ph, i),
                                               f'phases[{i}]')
                                  for i, ph in enumerate(phases)),
                     patches=tuple(from_mapping(SurfacePatch, p, f'patches[{i}]')
                                   for i, p in enumerate(patches)))
    except ConfigError as exc:
        raise ProfileError(f'{path}: {exc}') from None


def _per_wheel_surface(phase: dict, i: int) -> dict:
    """A phase mapping with its ``surface`` as four names, fl fr rl rr: one name for all
    wheels, or a mapping with every wheel."""
    surface = phase.get('surface')
    if isinstance(surface, str):
        return {**phase, 'surface': [surface] * 4}
    if isinstance(surface, dict):
        if set(surface) != set(WHEEL_NAMES):
            raise ConfigError(f'phases[{i}].surface: a per-wheel surface names every wheel '
                              f'({", ".join(WHEEL_NAMES)}), got {", ".join(map(str, surface))}')
        return {**phase, 'surface': [surface[w] for w in WHEEL_NAMES]}
    if surface is None:
        return phase
    raise ConfigError(f'phases[{i}].surface: expected a surface name or a mapping wheel -> '
                      f'surface, got {surface!r}')


def load_trace(path: str | Path) -> SpeedTrace:
    path = Path(path)
    scale = {'speed_kmh': M_PER_S_PER_KM_PER_H, 'speed_km_per_h': M_PER_S_PER_KM_PER_H,
             'speed_m_per_s': 1.0}
    try:
        with path.open(newline='') as f:
            rows = list(csv.reader(row for row in f if not row.startswith('#')))
    except UnicodeDecodeError as exc:
        raise ProfileError(f'{path}: not a text file (not UTF-8 at byte {exc.start}); '
                           'expected a CSV trace') from None
    if not rows or len(rows[0]) != 2 or rows[0][0] != 'time_s' or rows[0][1] not in scale:
        raise ProfileError(f'{path}: expected a header "time_s,<speed>" with <speed> one of '
                           f'{", ".join(scale)}; got {rows[0] if rows else "an empty file"}')
    k = scale[rows[0][1]]
    t, v = [], []
    for n, row in enumerate(rows[1:], start=2):
        try:
            ti, vi = float(row[0]), float(row[1]) * k
        except (ValueError, IndexError):
            raise ProfileError(f'{path}:{n}: expected two numbers, got {row}') from None
        if not (math.isfinite(ti) and math.isfinite(vi)) or vi < 0.0:
            raise ProfileError(f'{path}:{n}: time and speed must be finite, speed >= 0: {row}')
        if t and ti < t[-1]:
            raise ProfileError(f'{path}:{n}: time must increase, {ti} s follows {t[-1]} s')
        if len(t) >= 2 and ti == t[-1] == t[-2]:
            raise ProfileError(f'{path}:{n}: a third sample at {ti} s (two samples at one '
                               'time are a step; three are not defined)')
        t.append(ti)
        v.append(vi)
    if len(t) < 2:
        raise ProfileError(f'{path}: a trace needs at least two samples')
    return SpeedTrace(path.stem, tuple(t), tuple(v), cycle_phases(path.stem, t[-1]))


def cycle_phases(name: str, duration_s: float) -> tuple[tuple[str, float, float], ...]:
    """(name, start, end) of a shipped cycle's phases (data/phases.yaml); () if not listed or
    if the listed phases do not end at ``duration_s`` (a file of the same name that is not the
    shipped cycle)."""
    table = yaml.safe_load((DATA_DIR / 'phases.yaml').read_text())
    if name not in table:
        return ()
    out, start = [], 0.0
    for phase, end in table[name]:
        out.append((str(phase), start, float(end)))
        start = float(end)
    return tuple(out) if abs(start - duration_s) < 1e-9 else ()


def available_profiles() -> list[str]:
    """The shipped routes and cycles (data/phases.yaml is the cycles' phase table, not one)."""
    return sorted(p.stem for p in DATA_DIR.iterdir()
                  if p.suffix in ('.yaml', '.csv') and p.name != 'phases.yaml')


def load_profile(name_or_path: str | Path) -> Route | SpeedTrace:
    """A route (.yaml) or trace (.csv) by file path, or by the name of a shipped one
    (``paper_route``, ``wltc_class3b``, ...)."""
    path = Path(name_or_path)
    if not path.suffix:
        candidates = [DATA_DIR / f'{path.name}{ext}' for ext in ('.yaml', '.csv')]
        found = [c for c in candidates if c.is_file()]
        if not found or path.name not in available_profiles():
            raise ProfileError(f'unknown route or cycle {str(name_or_path)!r}; shipped: '
                               f'{", ".join(available_profiles())} (or give a .yaml/.csv path)')
        path = found[0]
    if not path.is_file():
        raise ProfileError(f'route or cycle file not found: {path}')
    if path.suffix == '.yaml':
        return load_route(path)
    if path.suffix == '.csv':
        return load_trace(path)
    raise ProfileError(f'{path}: a route is a .yaml file and a trace a .csv file')

"""Sweeps: many scenarios from one file, run through the composed runner on Dask distributed,
resumable and fault-isolated, collected into one results table.

    python -m ev_rig.sweep SWEEP.yaml [--out DIR] [--workers N] [--scheduler tcp://HOST:PORT]

A sweep file (strictly validated; every error names the file and the key)::

    name: band_study                 # the table's title (default: the file's stem)
    base:                            # the fields of a scenario (ev_rig.compose.scenario.Scenario),
      route: paper_route             #   or `scenario: NAME` for a shipped / given file (a run
                                     #   or an axis may name its own scenario instead)
      mechanics: motor_only
      duration_s: 2.0
    axes:                            # the cartesian product of these values
      torque_controller: [dtc, dtfc]
      strategy:                      # a group axis: each value sets several at once
        - {speed_controller: pi, master_strategy: vmsc}
        - {speed_controller: fl, master_strategy: mean, label: fl mean}   # named in tables
      controller.dtc.torque_band_n_m: [0.5, 2.0]   # any controller parameter, dotted
      plant.sim.ts_s: [2.5e-5, 5.0e-5]             # any plant parameter, dotted
      plant.wheels.rl.motor.r_r_ohm: [0.2205, 0.28665]   # a per-motor override
    runs:                            # and/or an explicit list of runs (each a set of values)
      - {speed_controller: fl}
    record: none                     # bags: none (deleted after the analysis, recorded with
                                     #   the scenario's profile as a scratch bag), or kept under
                                     #   DIR/runs/ with the scenario's own profile
                                     #   (scenario) or the profile ticks, windows or full
    plots:                           # metrics against an axis, one line per value of `by`
      - {x: controller.dtc.torque_band_n_m, y: energy_drawn_j, by: torque_controller}
    columns:                         # the metrics results.md shows (default: a summary)
      - motors.fl.estimator_flux_error_rms_wb
    report: compare                  # a study's own tables and plots besides the sweep's
                                     #   (ev_rig.studies.reports: compare, wltp, vmsc)

A scenario field (route, mechanics, torque_controller, speed_controller, master_strategy,
duration_s, recording ...) is set directly; ``plant.<key>`` and ``controller.<key>`` become
parameter overlays layered over the run's files (``plant: ros__parameters:`` and
``/**/inverter_controller: ros__parameters:``), checked as every parameter file is. The base
may name the run's files (``plant_params_file``, ``controllers_file``: layered, ``:``-separated,
as ``ev_rig.run`` takes them); the overlays go over them. ``plant_overlays`` (base only: plant
parameter files, ``:``-separated) and ``controller_overlays`` layer over the files of each run's
scenario (a shipped scenario's own overlays stay in force).

``report``: a study of the rig whose tables and plots the sweep writes too (``compare``: the
paper's Table 3 grid, ``wltp``: the cycle's energy and GTR 15 table, ``vmsc``: the master
strategies on unequal motors), from figures each worker computes with the run's analysis
(``result.json``'s ``report``). ``python -m ev_rig.compare``, ``python -m ev_rig.wltp`` and
``python -m ev_rig.vmsc`` write such a sweep file and run it.

Each run is keyed by a hash of its resolved scenario (every parameter it runs with) and the
rig's version; its result is written to ``DIR/runs/<key>/result.json`` as it finishes. A rerun
of the sweep skips the runs whose result is there and redoes the ones that failed. A run that
fails (a bad value, a diverging plant) is a row with its error; the others complete. The table:
``DIR/results.parquet`` and ``DIR/results.md``, one row per run, one column per axis and per
metric (the analysis' JSON, flattened: ``motors.fl.torque_ripple_rms_n_m``, ...).

Engine: Dask distributed. By default a LocalCluster of worker processes, one thread each, as
many as ``--workers`` (default: the machine's cores), on 127.0.0.1 with no dashboard, with the
worker settings of ros2_ws/config/dask/rig-workers.yaml; ``--scheduler`` attaches to a running
cluster instead (README: starting one, and how workers get the rig). Ctrl-C stops the workers
and writes the table of what finished.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import itertools
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from ev_common.config import ConfigError, config_dir, read_yaml_mapping, safe_load

#: The keys of a sweep file.
SWEEP_KEYS = ('name', 'base', 'axes', 'runs', 'record', 'plots', 'report', 'columns')
#: The key of a group axis's value that names it in tables (not a setting).
GROUP_LABEL = 'label'
#: ``record``: what of each run's bag is kept (none; the scenario's own profile; a profile).
RECORDS = ('none', 'scenario', 'ticks', 'windows', 'full')
#: The prefixes of parameter keys (anything else is a scenario field).
PLANT_PREFIX, CONTROLLER_PREFIX = 'plant.', 'controller.'
#: Scenario fields only the base or a group axis may set: the run's files, which the overlays
#: layer over (an axis of bare files would hide which parameter the runs differ in; a group
#: sets a whole configuration, e.g. a mechanics mode with its controller files).
_NOT_SWEPT = ('plant_params_file', 'controllers_file', 'controller_overlays')
#: Base-only keys that are not scenario fields: plant parameter files layered over each
#: run's scenario's (``:``-separated, as ``--plant-overlay`` takes them).
_BASE_ONLY = ('plant_overlays',)


class Report:
    """A study's tables and plots from a sweep's runs. ``row`` runs on the worker, after the
    run's analysis, and returns what the study needs of the run (JSON); the rest runs where
    the sweep was started, with the finished runs' results (the sweep's order; each has its
    ``values`` and that ``report``): ``figures`` gathers the figures of the study's table
    (JSON, or None when no run finished), ``render`` draws the table from them (also from a
    published page's figures, ev_rig.results), and ``write`` writes the study's files into
    ``out_dir`` (its plots only if ``plots``) and returns (the text to print, the files
    written). ``run_data``: whether ``row`` reads the run's arrays (RunData, the whole run in
    memory); a report that needs only the metrics gets ``data`` None and the run is analysed
    segment by segment, in memory bounded whatever its length."""

    run_data = True

    def row(self, metrics, data, metrics_json: dict) -> dict:
        raise NotImplementedError

    def figures(self, sweep: 'Sweep', results: list[dict]):
        raise NotImplementedError

    def render(self, figures) -> str:
        raise NotImplementedError

    def write(self, sweep: 'Sweep', results: list[dict], out_dir: Path, plots: bool = True
              ) -> tuple[str, list[Path]]:
        raise NotImplementedError


def reports() -> dict[str, Report]:
    """The studies a sweep can report as, by name (ev_rig.studies.reports)."""
    from ev_rig.studies.reports import REPORTS
    return REPORTS


def report_of(name: str) -> Report:
    return reports()[name]


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its values (axis name -> value), the scenario fields and the
    parameter overrides they make, and its key."""

    values: dict
    base: dict
    record: str
    #: the study's report (reports()) whose row each run computes, or None
    report: str | None = None

    def settings(self) -> dict:
        """The values with every group axis (a mapping of fields and parameters, e.g.
        ``strategy: {torque_controller: dtc, speed_controller: pi}``) spread out."""
        out = {}
        for k, v in self.values.items():
            if _is_group(k, v):
                out.update({gk: gv for gk, gv in v.items() if gk != GROUP_LABEL})
            else:
                out[k] = v
        return out

    def scenario_fields(self) -> dict:
        return {k: v for k, v in self.settings().items()
                if not k.startswith((PLANT_PREFIX, CONTROLLER_PREFIX))}

    def overrides(self, prefix: str) -> dict:
        return {k[len(prefix):]: v for k, v in self.settings().items() if k.startswith(prefix)}


def _is_group(name: str, value) -> bool:
    """A group axis: not a parameter key, and its values are mappings of settings."""
    return isinstance(value, dict) and not name.startswith((PLANT_PREFIX, CONTROLLER_PREFIX))


@dataclasses.dataclass(frozen=True)
class Sweep:
    name: str
    path: Path
    base: dict
    runs: tuple[RunSpec, ...]
    axes: tuple[str, ...]
    record: str
    #: (x axis, y metric, by axis or None) of each plot
    plots: tuple[tuple[str, str, str | None], ...] = ()
    #: each run's key (run_key of its resolved scenario), computed when the file is checked
    keys: tuple[str, ...] = ()
    #: the study this sweep also reports as (reports()), or None
    report: str | None = None
    #: the (torque, speed) controller pairs its runs use: what a worker compiles at start-up
    controllers: tuple[tuple[str, str], ...] = ()
    #: the metrics results.md shows (all are in results.parquet)
    columns: tuple[str, ...] = ()


def _nested(dotted: dict) -> dict:
    out: dict = {}
    for key, value in dotted.items():
        d = out
        parts = key.split('.')
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return out


class RunConfigError(ConfigError):
    """A run of a sweep does not resolve; ``cause`` is the run's own error (a study that
    built the sweep itself names only that)."""

    def __init__(self, message: str, cause: str) -> None:
        super().__init__(message)
        self.cause = cause


def load_sweep(path: str | Path, doc: dict | None = None) -> Sweep:
    """Read and check a sweep file (or ``doc``, the mapping it would hold; ``path`` then only
    names it): keys, axis values, and that every run resolves (files, parameters and values
    as for a single run), before anything runs."""
    from ev_rig.compose.scenario import Scenario
    path = Path(path)
    doc = read_yaml_mapping(path, 'sweep fields') if doc is None else dict(doc)
    unknown = sorted(set(doc) - set(SWEEP_KEYS))
    if unknown:
        raise ConfigError(f'{path}: unknown key {unknown[0]!r}; a sweep has '
                          f'{", ".join(SWEEP_KEYS)}')
    base = doc.get('base') or {}
    if not isinstance(base, dict):
        raise ConfigError(f'{path}: base: expected a mapping of scenario fields')
    fields = {f.name for f in dataclasses.fields(Scenario)} | {'scenario'}
    if 'sample_windows_s' in base:
        windows = base['sample_windows_s']
        if not isinstance(windows, list) or not all(
                isinstance(w, list) and len(w) == 2 and
                all(isinstance(x, (int, float)) for x in w) for w in windows):
            raise ConfigError(f'{path}: base.sample_windows_s: expected a list of [start, end] '
                              f'pairs (s), got {windows!r}')
        base['sample_windows_s'] = tuple((float(a), float(b)) for a, b in windows)
    for k in base:
        if k not in fields and k not in _BASE_ONLY:
            raise ConfigError(f'{path}: base.{k}: not a scenario field (fields: '
                              f'{", ".join(sorted(fields))})')
    record = doc.get('record', 'none')
    if record not in RECORDS:
        raise ConfigError(f'{path}: record: expected one of {", ".join(RECORDS)}, '
                          f'got {record!r}')
    report = doc.get('report')
    if report is not None and report not in reports():
        raise ConfigError(f'{path}: report: expected one of {", ".join(reports())}, '
                          f'got {report!r}')
    axes = doc.get('axes') or {}
    if not isinstance(axes, dict):
        raise ConfigError(f'{path}: axes: expected a mapping of name -> list of values')
    listed = doc.get('runs') or []
    if not isinstance(listed, list) or not all(isinstance(r, dict) for r in listed):
        raise ConfigError(f'{path}: runs: expected a list of mappings name -> value')
    for name, values in axes.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f'{path}: axes.{name}: expected a non-empty list of values')
    names = list(axes) + [k for r in listed for k in r if k not in axes]
    for name in names:
        values = axes.get(name) or [r[name] for r in listed if name in r]
        if all(_is_group(name, v) for v in values):
            for group in values:        # a group axis: each value is a set of settings
                for key in group:       # (a whole configuration: its files may be in it)
                    if key == GROUP_LABEL:
                        if not isinstance(group[key], str) or not group[key]:
                            raise ConfigError(f'{path}: {name}: {GROUP_LABEL}: expected a '
                                              f'name, got {group[key]!r}')
                        continue
                    _check_key(path, key, fields, files_allowed=True)
        else:
            _check_key(path, name, fields)
    combos = [dict(zip(axes, c)) for c in itertools.product(*axes.values())] if axes else []
    combos += [dict(r) for r in listed]
    if not combos:
        raise ConfigError(f'{path}: no runs: give axes, runs, or both')
    runs = tuple(RunSpec(c, dict(base), record, report) for c in combos)
    keys, pairs = [], []
    for i, spec in enumerate(runs):
        try:
            resolved = resolve_run(spec, None)
            keys.append(run_key(resolved))
            pairs.append((resolved.controller.torque_controller,
                          resolved.controller.speed_controller))
        except (ConfigError, ValueError) as exc:
            raise RunConfigError(f'{path}: run {i + 1} {_label(spec.values)}: {exc}',
                                 str(exc)) from None
    axes_names = tuple(dict.fromkeys(names))
    plots = []
    for i, spec in enumerate(doc.get('plots') or []):
        if not isinstance(spec, dict) or set(spec) - {'x', 'y', 'by'} or not {'x', 'y'} <= \
                set(spec):
            raise ConfigError(f'{path}: plots[{i}]: expected a mapping with x, y and '
                              f'optionally by')
        for k in ('x', 'by'):
            if spec.get(k) is not None and spec[k] not in axes_names:
                raise ConfigError(f'{path}: plots[{i}].{k}: {spec[k]!r} is not an axis of the '
                                  f'sweep ({", ".join(axes_names)})')
        plots.append((spec['x'], str(spec['y']), spec.get('by')))
    columns = doc.get('columns', list(_SUMMARY))
    if not isinstance(columns, list) or not all(isinstance(c, str) and c for c in columns):
        raise ConfigError(f'{path}: columns: expected a list of metric names (the analysis\' '
                          f'JSON, flattened: energy_drawn_j, motors.fl.torque_ripple_rms_n_m, '
                          f'...), got {columns!r}')
    return Sweep(str(doc.get('name') or path.stem), path, dict(base), runs, axes_names,
                 record, tuple(plots), tuple(keys), report, tuple(dict.fromkeys(pairs)),
                 tuple(columns))


def _check_key(path: Path, name: str, fields: set[str], files_allowed: bool = False) -> None:
    if name.startswith((PLANT_PREFIX, CONTROLLER_PREFIX)):
        if not all(name.split('.')[1:]):
            raise ConfigError(f'{path}: {name!r}: a dotted parameter key needs every part')
        return
    if name not in fields or (name in _NOT_SWEPT and not files_allowed):
        raise ConfigError(f'{path}: {name!r} is neither a scenario field a sweep sets nor a '
                          f'plant.<key> / controller.<key> parameter')


def _label(values: dict) -> str:
    return ', '.join(f'{k}={_value_label(v)}' for k, v in values.items())


def _value_label(v) -> str:
    """A value as a table shows it: a group's label, or its values joined (``dtc+pi``)."""
    if isinstance(v, dict):
        return str(v[GROUP_LABEL]) if GROUP_LABEL in v else '+'.join(str(x) for x in v.values())
    return str(v)


def resolve_run(spec: RunSpec, folder: Path | None):
    """The run's ResolvedScenario; its parameter overlays go to ``folder`` (a temporary one
    when None: checking only)."""
    import tempfile

    from ev_controllers.params import default_controllers_files
    from ev_rig.compose.scenario import Scenario, default_plant_params_file, load_scenario, resolve
    base, fields = dict(spec.base), spec.scenario_fields()
    name = fields.pop('scenario', base.pop('scenario', None))
    scenario = load_scenario(name) if name is not None else Scenario()
    plant_overlays = base.pop('plant_overlays', None)
    # the sweep's controller overlays go over the scenario's own, as its plant overlays do
    overlays = [o for o in (scenario.controller_overlays, base.pop('controller_overlays', None),
                            fields.pop('controller_overlays', None)) if o]
    # a run's or an axis's field overrides the base's
    s = scenario.replace(**{**base, **fields}).with_plant_overlay(plant_overlays)
    if overlays:
        s = s.replace(controller_overlays=os.pathsep.join(dict.fromkeys(overlays)))
    if spec.record not in ('none', 'scenario'):
        s = s.replace(recording=spec.record)
    tmp = None
    if folder is None:
        tmp = tempfile.TemporaryDirectory()
        folder = Path(tmp.name)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        plant, ctl = spec.overrides(PLANT_PREFIX), spec.overrides(CONTROLLER_PREFIX)
        if plant:
            f = folder / 'overlay.plant.yaml'
            f.write_text(yaml.safe_dump({'plant': {'ros__parameters': _nested(plant)}}))
            s = s.replace(plant_params_file=os.pathsep.join(
                [s.plant_params_file or str(default_plant_params_file()), str(f)]))
        if ctl:
            f = folder / 'overlay.controllers.yaml'
            f.write_text(yaml.safe_dump({'/**/inverter_controller':
                                         {'ros__parameters': _nested(ctl)}}))
            mechanics = s.mechanics or 'motor_only'
            s = s.replace(controllers_file=os.pathsep.join(
                [s.controllers_file or default_controllers_files(mechanics), str(f)]))
        return resolve(s)
    finally:
        if tmp is not None:
            tmp.cleanup()


def run_key(r) -> str:
    """A run's key: its resolved scenario (every parameter) and the rig's version. The
    overlays' folder is not part of it (the same values give the same key wherever)."""
    from ev_rig import __version__
    meta = {k: v for k, v in r.metadata().items()}
    scen = safe_load(meta['rig.scenario']['yaml'])
    for k in ('plant_params_files', 'controllers_files', 'plant_params_file', 'controllers_file',
              'controller_overlays'):
        scen.pop(k, None)
    meta['rig.scenario'] = yaml.safe_dump(scen, sort_keys=True)
    text = json.dumps({'rig': __version__, 'run': meta}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def flatten_metrics(m: dict, prefix: str = '') -> dict[str, Any]:
    """The analysis' metrics as flat columns: scalars as they are; per-motor entries by wheel
    (``motors.fl.torque_ripple_rms_n_m``); a motor's first step's rise time and overshoot;
    the energy breakdown's fields; lists of lists left out."""
    out: dict[str, Any] = {}
    for k, v in m.items():
        key = f'{prefix}{k}'
        if k == 'bag' and not prefix:
            continue            # where the bag was, not what the run did (the key says which)
        if k == 'commutations_per_s' and v:
            # per inverter leg (left a b c, right a b c), and their mean: the switching frequency
            for side, legs in zip(('left', 'right'), v):
                for leg, n in zip('abc', legs):
                    out[f'commutations_per_s.{side}.{leg}'] = n
            out['commutations_per_s_mean'] = sum(sum(legs) for legs in v) / 6.0
            continue
        if k == 'vehicle_speed_excursions':
            out['vehicle_speed_excursions_count'] = len(v)      # GTR 15: beyond the band
            continue
        if k == 'junctions':
            # per inverter leg (junctions.left.a.igbt_peak_degc ...), and the hottest of all
            for j in v:
                for jk, jv in j.items():
                    if jk not in ('side', 'leg'):
                        out[f'junctions.{j["side"]}.{j["leg"]}.{jk}'] = jv
            if v:
                out['junctions_igbt_peak_degc'] = max(j['igbt_peak_degc'] for j in v)
                out['junctions_diode_peak_degc'] = max(j['diode_peak_degc'] for j in v)
                out['junctions_above_limit_s'] = max(j['above_limit_s'] for j in v)
            continue
        if k == 'trips':
            # the inverters' trips: how many, and the first (inverter, leg, protection, time)
            out['trips_count'] = len(v)
            out['first_trip'] = (f'{v[0]["inverter"]} {v[0]["leg"]} {v[0]["protection"]} at '
                                 f'{v[0]["time_s"]:.4f} s' if v else 'none')
            continue
        if k == 'motors':
            for motor in v:
                w = motor['wheel']
                for mk, mv in motor.items():
                    if isinstance(mv, (int, float, str, bool)) and mk != 'wheel':
                        out[f'motors.{w}.{mk}'] = mv
                steps = motor.get('steps') or []
                if steps:
                    out[f'motors.{w}.first_step_rise_time_s'] = steps[0]['rise_time_s']
                    out[f'motors.{w}.first_step_overshoot_percent'] = \
                        steps[0]['overshoot_percent']
        elif isinstance(v, dict):
            out.update(flatten_metrics(v, f'{key}.'))
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out[key] = v
    return out


def run_one(spec: RunSpec, out_dir: str, key: str) -> dict:
    """One run on a worker: resolve, run, analyse, write its result file; never raises (a
    failure is a result with its error)."""
    folder = Path(out_dir) / 'runs' / key
    t0 = time.monotonic()
    result = {'key': key, 'values': spec.values, 'error': None, 'metrics': {}}
    try:
        from ev_rig.analysis.metrics import analyze, analyze_stream
        from ev_rig.compose.runner import run
        r = resolve_run(spec, folder)
        bag = folder / 'run.mcap'
        # a bag the sweep does not keep is only read back by the analysis, chunk by chunk:
        # not compressed, without CRCs and message indexes
        scratch = spec.record == 'none'
        res = run(r, bag, progress=False, compression='none' if scratch else 'zstd',
                  scratch=scratch)
        if res.interrupted:
            raise RuntimeError('interrupted')
        report = None if spec.report is None else report_of(spec.report)
        if report is None or not report.run_data:
            metrics, data = analyze_stream(bag, overview=False)
        else:
            metrics, data = analyze(bag)
        metrics_json = json.loads(json.dumps(dataclasses.asdict(metrics), default=float))
        result['metrics'] = flatten_metrics(metrics_json)
        if report is not None:
            result['report'] = report.row(metrics, data, metrics_json)
        result['sim_s_per_wall_s'] = res.real_time_factor
        # the cost of a simulated second on this worker (the kernel's compilation included):
        # a column of the table, not a metric (it is not the run's result)
        result['wall_s_per_sim_s'] = 1.0 / res.real_time_factor
        result['bag'] = str(bag) if spec.record != 'none' else None
        if spec.record == 'none':
            bag.unlink()
            for extra in folder.glob('run.metrics.json'):
                extra.unlink()
    except Exception as exc:        # the run's failure is its row; the sweep goes on
        result['error'] = f'{type(exc).__name__}: {exc}'
        if spec.record == 'none':
            # a scratch bag (uncompressed, unindexed; GBs for a cycle) is not kept, as for a
            # run that finishes: rerun the row with record: full to look into it
            for left in folder.glob('run.mcap*'):
                left.unlink()
    result['wall_s'] = time.monotonic() - t0
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'result.json.partial').write_text(json.dumps(result, default=str))
    os.replace(folder / 'result.json.partial', folder / 'result.json')
    return result


def finished(out_dir: Path, key: str) -> dict | None:
    """The result of run ``key`` if it finished without an error, else None (to run)."""
    f = out_dir / 'runs' / key / 'result.json'
    try:
        result = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    return result if result.get('error') is None else None


def write_table(sweep: Sweep, results: list[dict], out_dir: Path, plots: bool = True
                ) -> tuple[Path, Path]:
    """results.parquet and results.md: one row per run (the sweep's order), one column per
    axis, then status, error and every metric."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, metric_names = _table_rows(sweep, results)
    columns = list(sweep.axes) + ['key', 'status', 'error', 'wall_s', 'wall_s_per_sim_s'] \
        + metric_names
    table = {c: [_cell(row.get(c)) for row in rows] for c in columns}
    pq.write_table(pa.table({c: _column(v) for c, v in table.items()}),
                   out_dir / 'results.parquet')
    md = out_dir / 'results.md'
    md.write_text(f'# {sweep.name}\n\n' + render(summary_figures(sweep, rows, metric_names)))
    if plots:
        write_plots(sweep, rows, out_dir)
    return out_dir / 'results.parquet', md


def _table_rows(sweep: Sweep, results: list[dict]) -> tuple[list[dict], list[str]]:
    """The table's rows (one per run, the sweep's order: axes, key, status, error, timing,
    every metric) and the metrics' names."""
    by_key = {r['key']: r for r in results}
    rows = []
    metric_names: list[str] = []
    for spec, key in zip(sweep.runs, sweep.keys):
        r = by_key.get(key)
        row = {a: _value_label(spec.values[a]) if _is_group(a, spec.values.get(a))
               else spec.values.get(a) for a in sweep.axes}
        row['key'] = key
        row['status'] = 'not run' if r is None else ('failed' if r['error'] else 'ok')
        row['error'] = None if r is None else r['error']
        row['wall_s'] = None if r is None else r.get('wall_s')
        row['wall_s_per_sim_s'] = None if r is None else r.get('wall_s_per_sim_s')
        for name, value in (r or {}).get('metrics', {}).items():
            if name not in metric_names:
                metric_names.append(name)
            row[name] = value
        rows.append(row)
    return rows, metric_names


def summary_figures(sweep: Sweep, rows: list[dict], metric_names: list[str]) -> dict:
    """What results.md shows of the table ``rows`` (JSON): the axes, the columns shown, each
    run's values of them, status and error."""
    shown = list(sweep.axes) + ['status'] + [m for m in sweep.columns if m in metric_names] + [
        'wall_s_per_sim_s']

    def cell(v):        # a mapping or list as the table shows it (JSON would reorder a mapping)
        return str(v) if isinstance(v, (dict, list, tuple)) else v
    return {'axes': list(sweep.axes), 'columns': shown,
            'rows': [{c: cell(row.get(c)) for c in [*shown, 'error']} for row in rows]}


def render(figures: dict) -> str:
    """A sweep's summary table (results.md, a published block) from :func:`summary_figures`."""
    rows, shown = figures['rows'], figures['columns']
    lines = [f'{len(rows)} runs: {sum(r["status"] == "ok" for r in rows)} ok, '
             f'{sum(r["status"] == "failed" for r in rows)} failed, '
             f'{sum(r["status"] == "not run" for r in rows)} not run. Every column is in '
             f'results.parquet.', '', '| ' + ' | '.join(shown) + ' |',
             '|' + '---|' * len(shown)]
    for row in rows:
        lines.append('| ' + ' | '.join(_fmt(row.get(c)) for c in shown) + ' |')
    failed = [r for r in rows if r['status'] == 'failed']
    if failed:
        lines += ['', 'Failed runs:', ''] + [
            f'- {_label({a: r[a] for a in figures["axes"]})}: {r["error"]}' for r in failed]
    return '\n'.join(lines) + '\n'


def write_plots(sweep: Sweep, rows: list[dict], out_dir: Path) -> list[Path]:
    """``plot_<y>_vs_<x>.png`` per plot of the sweep file: the finished runs' metric y
    against axis x, one line per value of ``by``."""
    if not sweep.plots:
        return []
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    files = []
    for x, y, by in sweep.plots:
        fig, ax = plt.subplots(figsize=(6, 4))
        ok = [r for r in rows if r['status'] == 'ok' and isinstance(r.get(y), (int, float))]
        groups = sorted({str(r.get(by)) for r in ok}) if by else ['']
        for g in groups:
            pts = sorted((r[x], r[y]) for r in ok if not by or str(r.get(by)) == g)
            if pts:
                ax.plot(*zip(*pts), 'o-', label=f'{by} = {g}' if by else None)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.set_title(sweep.name)
        if by:
            ax.legend()
        ax.grid(True, alpha=0.3)
        f = out_dir / f'plot_{y}_vs_{x}.png'.replace('/', '_')
        fig.tight_layout()
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f)
    return files


#: The metrics results.md shows (every one is in the Parquet table).
_SUMMARY = ('motors.fl.torque_ripple_rms_n_m', 'motors.fl.torque_outside_band_fraction',
            'motors.fl.first_step_rise_time_s', 'motors.fl.first_step_overshoot_percent',
            'commutations_per_s_mean', 'vehicle_speed_error_max_km_per_h',
            'vehicle_speed_excursions_count', 'energy_drawn_j', 'energy_net_j')


def _cell(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def _column(values: list):
    import pyarrow as pa
    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} and kinds:
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    if kinds == {bool}:
        return pa.array(values, pa.bool_())
    return pa.array([None if v is None else str(v) for v in values], pa.string())


def _fmt(v) -> str:
    if v is None:
        return ''
    if isinstance(v, float):
        return 'nan' if math.isnan(v) else f'{v:.4g}'
    return str(v)


def prewarm(pairs: tuple[tuple[str, str], ...] = (('dtc', 'pi'), ('dtfc', 'pi'),
                                                  ('dtnc', 'pi'))) -> float:
    """Compile what a run compiles, once per process: a 10 ms run of each (torque, speed)
    controller pair. The compiled tick that hosts a law and a speed loop is compiled per
    process and pair (ev_common.jit), ~1-2 s each, so a fresh worker would pay it inside its
    first runs; the sweep pays it at start-up instead, in every worker at once. Returns the
    seconds it took."""
    import tempfile

    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        for law, speed in pairs:
            run(resolve(Scenario(duration_s=0.01, torque_controller=law,
                                 speed_controller=speed)),
                Path(d) / f'{law}_{speed}.mcap', progress=False)
    return time.perf_counter() - t0


def worker_config() -> dict:
    """The Dask settings of the workers that run sweeps (ros2_ws/config/dask/rig-workers.yaml,
    which says why each), as ``dask.config.set`` takes them: dotted keys."""
    doc = read_yaml_mapping(config_dir() / 'dask' / 'rig-workers.yaml', 'Dask settings')

    def flat(prefix: str, value) -> dict:
        if not isinstance(value, dict):
            return {prefix: value}
        out = {}
        for key, sub in value.items():
            out.update(flat(f'{prefix}.{key}' if prefix else key, sub))
        return out
    return flat('', doc)


#: How long a sweep waits for the scheduler of ``--scheduler`` to answer (s).
SCHEDULER_TIMEOUT_S = 10


class SchedulerError(RuntimeError):
    """The Dask scheduler a sweep was pointed at does not answer."""


def start_client(workers: int | None, scheduler: str | None):
    """A Dask client: of a running cluster at ``scheduler``, or of a LocalCluster of worker
    processes (one thread each) on 127.0.0.1 without a dashboard."""
    import dask
    from dask.distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=f'{SCHEDULER_TIMEOUT_S}s'), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise SchedulerError(
                f'--scheduler {scheduler}: no Dask scheduler answers there within '
                f'{SCHEDULER_TIMEOUT_S} s ({type(exc).__name__}: {exc}); start one '
                '(dask scheduler, then dask worker) or leave --scheduler out for a local '
                'cluster') from None
    # dashboard_address=None does not stop the scheduler's HTTP server (dask/distributed
    # #8136, #7207): it would take port 8787 on every interface it may; a random port on
    # loopback, without the dashboard's pages, is what is left of it
    with dask.config.set(worker_config()):
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, host='127.0.0.1',
                               dashboard_address='127.0.0.1:0',
                               scheduler_kwargs={'dashboard': False}, silence_logs=40)
    return Client(cluster), cluster


def run_sweep(sweep: Sweep, out_dir: Path, workers: int | None = None,
              scheduler: str | None = None, serial: bool = False,
              progress=print) -> list[dict]:
    """Run every run of ``sweep`` not finished yet; returns every run's result (those of
    earlier invocations included). ``serial``: in this process, without Dask (the reference
    the Dask runs are tested against)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    todo, results = [], []
    for spec, key in zip(sweep.runs, sweep.keys):
        done = finished(out_dir, key)
        if done is not None and sweep.report is not None and 'report' not in done:
            done = None     # finished by a sweep without this study's report: run it again
        if done is not None:
            results.append(done)
        elif key not in {k for k, _s in todo}:
            todo.append((key, spec))
    progress(f'sweep {sweep.name}: {len(sweep.runs)} runs, {len(results)} already done, '
             f'{len(todo)} to run -> {out_dir}')
    t0 = time.monotonic()
    if serial or not todo:
        for i, (key, spec) in enumerate(todo, 1):
            results.append(run_one(spec, str(out_dir), key))
            _report(progress, i, len(todo), results[-1], t0)
        return results
    client, cluster = start_client(workers, scheduler)
    try:
        # every worker compiles the run's compiled ticks now, in parallel
        client.run(prewarm, sweep.controllers or (('dtc', 'pi'),))
        progress(f'  cluster: {client.scheduler_info()["address"]} with '
                 f'{len(client.scheduler_info()["workers"])} worker(s), ready (compiled) '
                 f'after {time.monotonic() - t0:.1f} s')
        from dask.distributed import as_completed
        futures = [client.submit(run_one, spec, str(out_dir), key, key=f'ev_rig-run-{key}',
                                 pure=False) for key, spec in todo]
        for i, fut in enumerate(as_completed(futures), 1):
            results.append(fut.result())
            _report(progress, i, len(todo), results[-1], t0)
    except KeyboardInterrupt:
        progress('  interrupted: stopping the workers; the table holds what finished')
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results


def _finished(sweep: Sweep, results: list[dict]) -> list[dict]:
    """The finished runs' results with a report, in the sweep's order."""
    by_key = {r['key']: r for r in results if r.get('error') is None and 'report' in r}
    return [by_key[k] for k in dict.fromkeys(sweep.keys) if k in by_key]


def write_report(sweep: Sweep, results: list[dict], out_dir: Path, plots: bool = True
                 ) -> tuple[str, list[Path]]:
    """The sweep's study report (``report:``) over its finished runs, in the sweep's order."""
    return report_of(sweep.report).write(sweep, _finished(sweep, results), out_dir, plots)


def _report(progress, i: int, n: int, r: dict, t0: float) -> None:
    status = f'failed: {r["error"]}' if r['error'] else f'{r["wall_s"]:.1f} s'
    progress(f'  [{i}/{n}] {_label(r["values"])}: {status} ({time.monotonic() - t0:.0f} s '
             'so far)')


def add_sweep_arguments(ap: argparse.ArgumentParser) -> None:
    """The engine's options, on the sweep command and on the studies that run as sweeps."""
    ap.add_argument('--workers', type=int, help='local worker processes (default: cores)')
    ap.add_argument('--scheduler', help='attach to a running Dask scheduler, tcp://HOST:PORT')
    ap.add_argument('--serial', action='store_true', help='run in this process, no Dask')
    ap.add_argument('--fresh', action='store_true', help='forget earlier results first')
    ap.add_argument('--no-plots', action='store_true', help="write no plot of the study's")
    ap.add_argument('--publish', metavar='DOC[/BLOCK]', type=_publish_name,
                    help='also write the table into docs/results/DOC.md (block BLOCK), with '
                         'the figures, the command and the machine in DOC.json '
                         '(ev_rig.results)')


def _publish_name(value: str) -> str:
    from ev_rig.results import check_name
    try:
        return check_name(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def execute(sweep: Sweep, out: Path, args: argparse.Namespace, command: str = '') -> int:
    """Run ``sweep`` into ``out`` with the engine's options, write its table (and its study's
    report), print them, publish the study's table (or the sweep's) with ``--publish``; exit
    status 0, or 1 where a run failed or did not run (nothing is published then)."""
    if args.fresh and (out / 'runs').exists():
        shutil.rmtree(out / 'runs')
    try:
        results = run_sweep(sweep, out, args.workers, args.scheduler, args.serial,
                            progress=lambda s: print(s, flush=True))
    except SchedulerError as exc:    # before any run: nothing to keep
        print(f'error: {exc}', file=sys.stderr)
        return 2
    parquet, md = write_table(sweep, results, out, plots=not args.no_plots)
    print(f'\n{md.read_text()}\nwrote {parquet} and {md}')
    if sweep.report is not None:
        text, files = write_report(sweep, results, out, plots=not args.no_plots)
        print(f'\n{text}\n\n{sweep.report}: ' + ', '.join(str(f) for f in files))
    failed = [r for r in results if r['error']]
    status = 1 if failed or len(results) < len(sweep.runs) else 0
    if getattr(args, 'publish', None) and status == 0:
        from ev_rig.results import publish
        if sweep.report is not None:
            kind, figures = sweep.report, report_of(sweep.report).figures(
                sweep, _finished(sweep, results))
        else:
            kind = 'sweep'
            figures = summary_figures(sweep, *_table_rows(sweep, results))
        page = publish(args.publish, kind, figures, command or f'python -m ev_rig.sweep '
                       f'{sweep.path}', title=sweep.name)
        print(f'published {args.publish} in {page}')
    return status


def _check_workers(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers must be >= 1, got {args.workers}')


def run_study(doc: dict, out: Path, args: argparse.Namespace, command: str = '') -> int:
    """A study of the rig (ev_rig.compare, ev_rig.wltp) as the sweep ``doc``: checked as a
    sweep file is (every run resolves, before any runs; a bad file is named in one line, as
    by ev_rig.run), written to ``out/sweep.yaml`` (rerun it with ``python -m ev_rig.sweep``),
    and run with the engine's options; ``command``: the study's command line (what a
    published table names)."""
    path = out / 'sweep.yaml'
    try:
        _check_workers(args)
        sweep = load_sweep(path, doc)
    except RunConfigError as exc:
        print(f'error: {exc.cause}', file=sys.stderr)
        return 2
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f'error: cannot create the study\'s folder {out}: {exc.strerror}', file=sys.stderr)
        return 2
    path.write_text(f'# written by the study; rerun: python -m ev_rig.sweep {path}\n'
                    + yaml.safe_dump(doc, sort_keys=False))
    return execute(sweep, out, args, command)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.sweep', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('sweep', help='the sweep file (YAML)')
    ap.add_argument('--out', type=Path, help='output folder (default: out/sweeps/<name>)')
    add_sweep_arguments(ap)
    args = ap.parse_args(argv)
    try:
        sweep = load_sweep(args.sweep)
        _check_workers(args)
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    from ev_rig.results import command_line
    return execute(sweep, args.out or Path('out') / 'sweeps' / sweep.name, args,
                   command_line('python -m ev_rig.sweep', argv))


if __name__ == '__main__':
    sys.exit(main())

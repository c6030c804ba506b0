"""Sweeps (ev_rig.sweep): a sweep file's errors are named; runs on a local Dask cluster give
exactly the metrics of the same runs done serially; a rerun skips what finished and redoes what
failed; a failing run is a row with its error and the others complete."""
import json
import os
from pathlib import Path

import pytest
import yaml

from ev_common.config import ConfigError
from ev_rig.sweep import load_sweep, main, resolve_run, run_key, run_sweep, write_table

BASE = {'route': 'paper_route', 'mechanics': 'motor_only', 'duration_s': 0.02}


def _file(tmp_path, **doc) -> Path:
    path = tmp_path / 'sweep.yaml'
    path.write_text(yaml.safe_dump({'base': BASE, **doc}, sort_keys=False))
    return path


@pytest.mark.parametrize('doc,named', [
    ({'axes': {'torque_controller': ['dtc']}, 'bogus': 1}, "unknown key 'bogus'"),
    ({'axes': {'torque_controler': ['dtc']}}, "'torque_controler' is neither a scenario field"),
    ({'axes': {'torque_controller': 'dtc'}}, 'axes.torque_controller: expected a non-empty'),
    ({'axes': {'torque_controller': ['dtx']}}, "run 1 torque_controller=dtx: torque_controller: "
                                              "unknown torque controller 'dtx'"),
    ({'axes': {'plant.motor.r_s_ohmm': [0.2]}}, 'unknown parameter motor.r_s_ohmm'),
    ({'axes': {'controller.dtc.torque_band_n_m': [0.5, -1.0]}},
     'run 2 controller.dtc.torque_band_n_m=-1.0'),
    ({'axes': {'torque_controller': ['dtc']}, 'record': 'some'}, 'record: expected one of'),
    ({'axes': {'plant_params_file': ['x.yaml']}}, "'plant_params_file' is neither"),
    ({}, 'no runs: give axes, runs, or both'),
    ({'axes': {'torque_controller': ['dtc']}, 'plots': [{'x': 'mass', 'y': 'energy_drawn_j'}]},
     "plots[0].x: 'mass' is not an axis"),
])
def test_sweep_file_errors_are_named(tmp_path, doc, named):
    path = _file(tmp_path, **doc)
    with pytest.raises(ConfigError) as err:
        load_sweep(path)
    assert str(path) in str(err.value) and named in str(err.value), str(err.value)


def test_the_cli_names_a_bad_file_in_one_line(tmp_path, capsys):
    assert main([str(_file(tmp_path, axes={'torque_controller': ['dtx']}))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('error: ') and "'dtx'" in err[0]


def test_a_parameter_axis_reaches_the_run(tmp_path):
    """A dotted plant or controller key is layered over the run's files and is in force in
    the resolved run (and so in its bag's metadata and its key)."""
    sweep = load_sweep(_file(tmp_path, axes={'plant.wheels.rl.motor.r_r_ohm': [0.28665],
                                             'controller.dtc.torque_band_n_m': [2.0]}))
    r = resolve_run(sweep.runs[0], tmp_path / 'o')
    assert r.controller.dtc.torque_band_n_m == 2.0
    assert r.plant.motors[2].r_r_ohm == 0.28665 and r.plant.motors[0].r_r_ohm != 0.28665
    other = load_sweep(_file(tmp_path, axes={'controller.dtc.torque_band_n_m': [2.0]}))
    assert run_key(r) != run_key(resolve_run(other.runs[0], None))


def test_a_local_dask_cluster_gives_the_serial_metrics(tmp_path):
    """Four runs (2 torque controllers x 2 bands) on a LocalCluster of 2 worker processes and
    the same four serially: identical metrics, run by run (the runs are deterministic)."""
    path = _file(tmp_path, axes={'torque_controller': ['dtc', 'dtfc'],
                                 'controller.dtc.torque_band_n_m': [0.5, 2.0]})
    sweep = load_sweep(path)
    serial = run_sweep(sweep, tmp_path / 'serial', serial=True, progress=lambda s: None)
    lines = []
    dask = run_sweep(sweep, tmp_path / 'dask', workers=2, progress=lines.append)
    assert any('cluster: tcp://127.0.0.1:' in x for x in lines)
    # (json: NaN metrics of so short a run compare equal as text, as they are written)
    a = {r['key']: json.dumps(r['metrics'], sort_keys=True) for r in serial}
    b = {r['key']: json.dumps(r['metrics'], sort_keys=True) for r in dask}
    assert len(a) == 4 and a == b
    assert all(r['error'] is None for r in serial + dask)
    # the band axis reaches the law that reads it: DTC's hysteresis band moves its energy,
    # DTFC's fuzzy torque stage has no band (it reads no P_T_BAND) and gives the same bytes
    by = {(r['values']['torque_controller'], r['values']['controller.dtc.torque_band_n_m']):
          r['metrics']['energy_drawn_j'] for r in serial}
    assert by[('dtc', 2.0)] != by[('dtc', 0.5)]
    assert by[('dtfc', 2.0)] == by[('dtfc', 0.5)]


def test_resume_skips_finished_runs_and_a_failing_run_is_a_row(tmp_path):
    """A run that fails while running (a weights file that is not there: it resolves, and
    fails when the law is built) is a row with its error; the other runs complete, no bag is
    kept (record: none); a rerun skips the finished ones and tries the failed one again."""
    path = _file(tmp_path, axes={'torque_controller': ['dtc', 'dtfc']},
                 runs=[{'torque_controller': 'dtnc',
                        'controller.dtnc.weights_file': str(tmp_path / 'none.npz')}],
                 plots=[{'x': 'torque_controller', 'y': 'energy_drawn_j'}])
    sweep = load_sweep(path)
    out = tmp_path / 'out'
    first = run_sweep(sweep, out, serial=True, progress=lambda s: None)
    failed = [r for r in first if r['error']]
    assert len(first) == 3 and len(failed) == 1
    assert 'none.npz' in failed[0]['error'] and failed[0]['values']['torque_controller'] == 'dtnc'
    assert not list(out.rglob('*.mcap'))
    done = sorted(out.glob('runs/*/result.json'))
    stamps = {p: p.stat().st_mtime_ns for p in done}
    lines = []
    again = run_sweep(sweep, out, serial=True, progress=lines.append)
    assert '3 runs, 2 already done, 1 to run' in lines[0]
    ok = [p for p in done if json.loads(p.read_text())['error'] is None]
    assert len(ok) == 2 and all(p.stat().st_mtime_ns == stamps[p] for p in ok)
    parquet, md = write_table(sweep, again, out)
    import pyarrow.parquet as pq
    table = pq.read_table(parquet).to_pylist()
    assert [row['status'] for row in table] == ['ok', 'ok', 'failed']
    assert table[0]['torque_controller'] == 'dtc' and table[0]['energy_drawn_j'] > 0
    assert 'Failed runs:' in md.read_text() and 'none.npz' in md.read_text()
    assert os.path.getsize(parquet) > 0
    assert (out / 'plot_energy_drawn_j_vs_torque_controller.png').stat().st_size > 1000


def test_a_group_axis_sets_several_fields_at_once(tmp_path):
    """``strategy: [{torque_controller: dtc, speed_controller: pi}, ...]``: each value is a set
    of settings (the paper's strategies are pairs); the product runs over the groups, the
    table shows a group as its values joined, and a bad key inside a group is named."""
    sweep = load_sweep(_file(tmp_path, axes={
        'strategy': [{'torque_controller': 'dtc', 'speed_controller': 'pi'},
                     {'torque_controller': 'dtfc', 'speed_controller': 'fl'}],
        'plant.vehicle.mass_kg': [1309.0, 1771.0]}))
    assert len(sweep.runs) == 4
    r = resolve_run(sweep.runs[3], None)
    assert (r.controller.torque_controller, r.controller.speed_controller) == ('dtfc', 'fl')
    assert r.plant.vehicle.mass_kg == 1771.0
    _parquet, md = write_table(sweep, [], tmp_path / 'out')
    assert '| dtfc+fl | 1771 | not run |' in md.read_text()
    with pytest.raises(ConfigError, match="'speed_controler' is neither"):
        load_sweep(_file(tmp_path, axes={'strategy': [{'speed_controler': 'pi'}]}))

"""Sweeps (ev_rig.sweep): a sweep file's errors are named; runs on a local Dask cluster give
exactly the metrics of the same runs done serially; a rerun skips what finished and redoes what
failed; a failing run is a row with its error and the others complete."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from ev_common.config import ConfigError
from ev_rig.studies.sweep import load_sweep, main, resolve_run, run_key, run_sweep, write_table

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
    ({'axes': {'torque_controller': ['dtnc'],
               'controller.dtnc.weights_file': ['no_such_weights.npz']}},
     "run 1 torque_controller=dtnc, controller.dtnc.weights_file=no_such_weights.npz: "
     "torque controller 'dtnc' refuses its parameters"),
    ({}, 'no runs: give axes, runs, or both'),
    ({'axes': {'torque_controller': ['dtc']}, 'report': 'table3'}, 'report: expected one of'),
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


def test_a_scheduler_that_is_not_there_is_named_before_any_run(tmp_path, capsys):
    """--scheduler at a port nothing listens on: one named error line, exit 2, within the
    connection timeout, and no run started (no run folder written)."""
    import socket
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        port = sock.getsockname()[1]        # free, and closed again: nothing listens there
    out = tmp_path / 'out'
    assert main([str(_file(tmp_path, axes={'torque_controller': ['dtc']})), '--scheduler',
                 f'tcp://127.0.0.1:{port}',
                 '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f'error: --scheduler tcp://127.0.0.1:{port}: '
                                               'no Dask scheduler answers there'), err
    assert not (out / 'runs').exists() or not any((out / 'runs').iterdir())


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
    """A run that fails while running (a DC link of 1 nF: it resolves, and RK4 at h = 50 us
    diverges on its 0.25 ns time constant within the first tick) is a row with its error; the
    other runs complete, no bag is kept (record: none), the failed run's scratch bag neither;
    a rerun skips the finished ones and tries the failed one again."""
    path = _file(tmp_path, axes={'torque_controller': ['dtc', 'dtfc']},
                 runs=[{'torque_controller': 'dtnc',
                        'plant.battery.dc_link_capacitance_f': 1.0e-9}],
                 plots=[{'x': 'torque_controller', 'y': 'energy_drawn_j'}])
    sweep = load_sweep(path)
    out = tmp_path / 'out'
    first = run_sweep(sweep, out, serial=True, progress=lambda s: None)
    failed = [r for r in first if r['error']]
    assert len(first) == 3 and len(failed) == 1
    assert 'non-finite' in failed[0]['error'] and \
        failed[0]['values']['torque_controller'] == 'dtnc'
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
    assert 'Failed runs:' in md.read_text() and 'non-finite' in md.read_text()
    assert os.path.getsize(parquet) > 0
    assert (out / 'plot_energy_drawn_j_vs_torque_controller.png').stat().st_size > 1000


def test_a_runs_field_overrides_the_bases(tmp_path):
    """A field of a run or of an axis that the base also sets: the run's value is in force."""
    sweep = load_sweep(_file(tmp_path, base={**BASE, 'torque_controller': 'dtc'},
                             axes={'torque_controller': ['dtfc']},
                             runs=[{'torque_controller': 'dtnc'}]))
    assert [resolve_run(r, None).controller.torque_controller for r in sweep.runs] == [
        'dtfc', 'dtnc']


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


# --- the studies as sweeps -------------------------------------------------------------------

SWEEPS = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config' / 'sweeps'


def test_the_shipped_study_sweeps_are_what_the_study_commands_run():
    """ros2_ws/config/sweeps/{compare,wltp,vmsc}.yaml are the sweeps python -m ev_rig.compare,
    python -m ev_rig.wltp and python -m ev_rig.vmsc build with their defaults, and each
    resolves (every run checked)."""
    from ev_controllers.params import MASTER_STRATEGIES, SPEED_CONTROLLERS, TORQUE_CONTROLLERS
    from ev_rig.studies import compare, vmsc, wltp
    built = {'compare': compare.sweep_document(TORQUE_CONTROLLERS, SPEED_CONTROLLERS),
             'wltp': wltp.sweep_document('wltc_class3b', wltp.DEFAULT_COMBOS),
             'vmsc': vmsc.sweep_document([name for name, _side in vmsc.SCENARIOS.values()],
                                         list(MASTER_STRATEGIES))}
    runs = {'compare': 9, 'wltp': 6, 'vmsc': 3 * len(MASTER_STRATEGIES)}
    for name, doc in built.items():
        shipped = yaml.safe_load((SWEEPS / f'{name}.yaml').read_text())
        assert shipped == json.loads(json.dumps(doc)), name      # tuples as YAML lists
        sweep = load_sweep(SWEEPS / f'{name}.yaml')
        assert sweep.report == name and len(sweep.runs) == runs[name]


def test_the_comparison_as_a_sweep_gives_the_table_of_its_runs(tmp_path, capsys):
    """python -m ev_rig.compare (now a sweep on Dask) on a short scenario: its table.md is the
    table of the cells computed directly from the same scenarios (ev_rig.compose.runner, then the
    analysis and compare.cell_of in this process), and a rerun skips both runs."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    from ev_rig.studies.compare import Cell, cell_of, table
    from ev_rig.studies.compare import main as compare_main
    scenario = tmp_path / 'short.yaml'
    scenario.write_text(yaml.safe_dump({'route': 'paper_route', 'mechanics': 'motor_only',
                                        'duration_s': 0.05, 'recording': 'full'}))
    out = tmp_path / 'compare'
    args = ['--scenario', str(scenario), '--torque-controller', 'dtc,dtfc',
            '--speed-controller', 'pi', '--out', str(out), '--workers', '2', '--no-plots']
    assert compare_main(args) == 0
    cells = []
    for tc in ('dtc', 'dtfc'):
        r = resolve(Scenario(route='paper_route', mechanics='motor_only', duration_s=0.05,
                             recording='full', torque_controller=tc, speed_controller='pi'))
        bag = tmp_path / f'{tc}.mcap'
        run(r, bag, progress=False)
        m, d = analyze(bag)
        cells.append(cell_of(m, d))
    # the cells' bag paths differ (the sweep keeps its own): the table does not show them
    assert (out / 'table.md').read_text() == table(cells) + '\n'
    written = [Cell(**c) for c in json.loads((out / 'compare.json').read_text())]
    assert [c.torque_controller for c in written] == ['dtc', 'dtfc']
    assert all(Path(c.bag).exists() for c in written)     # the plots read them
    capsys.readouterr()
    assert compare_main(args) == 0
    assert 'sweep compare: 2 runs, 2 already done, 0 to run' in capsys.readouterr().out


def test_the_wltp_study_pairs_each_cycle_run_with_its_paper_route_run(tmp_path, capsys):
    """python -m ev_rig.wltp --duration (a slice of the cycle), serial: one row per
    combination, each with the cycle run's metrics and its own combination's paper-route
    energy, equal to summary_row of the metrics the analysis gives for the same scenarios."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    from ev_rig.studies.wltp import main as wltp_main
    from ev_rig.studies.wltp import summary_row
    out = tmp_path / 'wltp'
    assert wltp_main(['--controller-pairs', 'dtc:pi,dtfc:fl', '--duration', '0.5', '--out',
                      str(out), '--serial', '--no-plots']) == 0
    rows = json.loads((out / 'wltp.json').read_text())
    assert [(r['torque_controller'], r['speed_controller']) for r in rows] == [
        ('dtc', 'pi'), ('dtfc', 'fl')]

    def metrics(route, mechanics, duration, t, sc):
        r = resolve(Scenario(route=route, mechanics=mechanics, duration_s=duration,
                             torque_controller=t, speed_controller=sc))
        bag = tmp_path / f'{route}_{t}.mcap'
        run(r, bag, progress=False)
        import dataclasses
        return json.loads(json.dumps(dataclasses.asdict(analyze(bag)[0]), default=float))
    for row, (t, sc) in zip(rows, (('dtc', 'pi'), ('dtfc', 'fl'))):
        expected = summary_row(metrics('wltc_class3b', 'vehicle', 0.5, t, sc),
                               metrics('paper_route', 'motor_only', None, t, sc))
        for k, v in expected.items():
            if k != 'wall_s':       # the cost of the run, not its result
                assert json.dumps(row[k]) == json.dumps(v), k     # NaN (a phase not ended)


def test_the_worker_settings_file_is_what_dask_reads_from_its_config_folder():
    """Workers started by hand read the same file through DASK_CONFIG (the README's
    command): Dask's own parser of the folder gives the settings the local cluster sets."""
    from ev_common.config import config_dir
    from ev_rig.studies.sweep import worker_config
    code = ('import json, dask, distributed; '
            'print(json.dumps([dask.config.get("distributed.worker.profile.enabled"), '
            'dask.config.get("distributed.nanny.pre-spawn-environ")]))')
    env = {**os.environ, 'DASK_CONFIG': str(config_dir() / 'dask')}
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                         text=True, check=True, timeout=120).stdout
    profile, environ = json.loads(out)
    cfg = worker_config()
    assert cfg == {'distributed.worker.profile.enabled': False,
                   'distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_': None}
    assert profile is False
    assert environ['MALLOC_TRIM_THRESHOLD_'] is None and environ['OMP_NUM_THREADS'] == 1


def test_the_local_cluster_listens_on_loopback_only_and_serves_no_dashboard():
    """The default cluster (start_client without a scheduler): every listening TCP socket of
    this process and of its worker processes is on 127.0.0.1 (the OS's own table, via
    psutil), none is Dask's usual 8787, the scheduler serves no dashboard page, and the
    workers run with ros2_ws/config/dask/rig-workers.yaml: no profiler, glibc's malloc."""
    import urllib.error
    import urllib.request

    import psutil

    from ev_rig.studies.sweep import start_client
    client, cluster = start_client(2, None)
    try:
        me = psutil.Process()
        listening = [c.laddr for p in [me, *me.children(recursive=True)]
                     for c in p.net_connections(kind='tcp') if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 3, listening       # the scheduler and two workers at least
        assert {a.ip for a in listening} == {'127.0.0.1'}, listening
        assert 8787 not in {a.port for a in listening}
        port = next(iter(cluster.scheduler.http_server._sockets.values())).getsockname()[1]
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(f'http://127.0.0.1:{port}/status', timeout=10)
        assert err.value.code == 404
        # nor do the workers sample the runs' stacks for the dashboard's profile (every
        # 10 ms by default, each time taking the GIL from the run)
        profiling = client.run(lambda: __import__('dask').config.get(
            'distributed.worker.profile.enabled'))
        assert list(profiling.values()) == [False, False]
        # nor do they get the nanny's MALLOC_TRIM_THRESHOLD_ (a serial run does not either)
        trim = client.run(lambda: __import__('os').environ.get('MALLOC_TRIM_THRESHOLD_'))
        assert list(trim.values()) == [None, None]
        assert 'OMP_NUM_THREADS' in __import__('dask').config.get(
            'distributed.nanny.pre-spawn-environ')      # Dask's other defaults stay
    finally:
        client.close()
        cluster.close()

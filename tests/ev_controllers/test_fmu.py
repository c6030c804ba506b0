"""An FMU as the speed controller (ev_controllers.fmu): a PI with clamping anti-windup written in
C against the FMI 2.0 headers (examples/fmu), built with the system C compiler at test
time, against the rig's own PI (numba, ev_controllers.speed): the same torque references, tick
by tick, alone and on the paper route through the composed runner and the graph; every bad
input named before the run, a failing doStep named during it."""
import dataclasses
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from ev_common.bag import read_metadata, recording_problems
from ev_common.config import ConfigError
from ev_controllers.params import default_controllers_files, load_inverter_controller_params
from ev_controllers.speed import SpeedPi

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / 'examples' / 'fmu' / 'build_fmu.py'
TC_S = 1e-3

pytestmark = pytest.mark.skipif(shutil.which(os.environ.get('CC', 'gcc')) is None,
                                reason='no C compiler to build the test FMU')


def _build(out: Path, *flags: str, model: str = 'pi_speed') -> Path:
    subprocess.run([sys.executable, str(BUILD), model, str(out), *flags], check=True,
                   capture_output=True, timeout=120)
    return out


@pytest.fixture(scope='module')
def folder(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp('fmu')
    _build(d / 'pi_speed.fmu')
    return d


def _rig_pi(mechanics: str = 'motor_only'):
    """The rig's PI parameters in force (the controllers files of the mechanics mode)."""
    return load_inverter_controller_params(default_controllers_files(mechanics))


def _mapping(folder: Path, name: str = 'map.yaml', mechanics: str = 'motor_only',
             **changes) -> Path:
    """A mapping of the test FMU with the rig's PI gains and limits (and ``changes``)."""
    p = _rig_pi(mechanics)
    doc = {'fmu': 'pi_speed.fmu', 'reference': 'omega_ref_rad_per_s',
           'measurement': 'omega_rad_per_s', 'output': 'torque_ref_n_m',
           'torque_limit_n_m': p.speed_pi.torque_limit_n_m,
           'parameters': {'kp': p.speed_pi.kp_n_m_s_per_rad, 'ki': p.speed_pi.ki_n_m_per_rad,
                          'torque_limit_n_m': p.speed_pi.torque_limit_n_m,
                          'lower_limit_n_m': -p.speed_pi.torque_limit_n_m
                          - p.friction_brake.reach_n_m}}
    for key, value in changes.items():
        if value is None:
            doc.pop(key)
        elif key == 'parameters':
            doc['parameters'].update(value)
        else:
            doc[key] = value
    path = folder / name
    path.write_text(yaml.safe_dump(doc))
    return path


def _overlay(folder: Path, mapping: Path, name: str = 'fmu.controllers.yaml') -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'plugins': {'fmu': {'mapping_file': str(mapping)}}}}}))
    return path


def _loop(folder: Path, mapping: Path):
    from ev_controllers.fmu import FmuParams, FmuSpeedLoop
    p = dataclasses.replace(_rig_pi(), speed_controller='fmu',
                            plugins={'fmu': FmuParams(str(mapping))})
    return FmuSpeedLoop(p, TC_S)


def test_the_fmu_steps_as_the_rigs_pi_tick_by_tick(folder):
    """3000 ticks of random references and speeds, through both limits and back: the C unit
    and the numba PI give the same torque references, bit for bit (the same products and sums
    in the same order, IEEE double, no contraction in either)."""
    p = _rig_pi()
    pi = SpeedPi(p.speed_pi, TC_S, p.friction_brake.reach_n_m)
    fmu = _loop(folder, _mapping(folder))
    rng = np.random.default_rng(7)
    # a reference that steps between -150 and 150 rad/s every 200 ticks, a noisy speed that
    # lags it: both limits are reached and left
    ref = np.repeat(rng.uniform(-150.0, 150.0, 15), 200)
    speed = np.convolve(ref, np.full(400, 1 / 400), mode='same') + rng.normal(0, 2.0, ref.size)
    a = np.array([pi.step(r, w) for r, w in zip(ref, speed)])
    b = np.array([fmu.step(r, w) for r, w in zip(ref, speed)])
    limit = p.speed_pi.torque_limit_n_m
    assert np.any(a == limit) and np.any(a == -limit - p.friction_brake.reach_n_m)
    assert np.array_equal(a, b)


def test_each_loop_is_a_fresh_instance(folder):
    """Two loops of one FMU (the two inverters; or a run after another) share no state: the
    second starts from I = 0 whatever the first did: its first output is kp e exactly
    (e = 1 rad/s, within the limit), where the first loop has integrated 50 ticks of it."""
    mapping = _mapping(folder)
    first = _loop(folder, mapping)
    for _ in range(50):
        first.step(1.0, 0.0)
    second = _loop(folder, mapping)
    p = _rig_pi()
    integral = 50 * p.speed_pi.ki_n_m_per_rad * TC_S
    assert first.step(1.0, 0.0) == pytest.approx(p.speed_pi.kp_n_m_s_per_rad + integral,
                                                 rel=1e-12)    # 50 sums: last-bit roundings
    assert second.step(1.0, 0.0) == p.speed_pi.kp_n_m_s_per_rad * 1.0


@pytest.fixture(scope='module')
def route_runs(folder):
    """The whole paper route (20 s) with the rig's PI and with the FMU, through the composed
    runner."""
    from ev_rig.testing import run_sil
    overlay = _overlay(folder, _mapping(folder))
    return {name: run_sil(folder / name, **fields) for name, fields in (
        ('pi', {'speed_controller': 'pi'}),
        ('fmu', {'speed_controller': 'fmu', 'controller_overlays': str(overlay)}))}


def test_on_the_paper_route_the_fmu_run_is_the_pi_run(route_runs):
    """Torque references, wheel speeds and the motors' torques of the two bags are equal:
    the FMU is the controller the rig's PI is, in the closed loop."""
    pi, fmu = route_runs['pi'].data, route_runs['fmu'].data
    assert np.array_equal(pi.torque_ref, fmu.torque_ref)
    assert np.array_equal(pi.wheel_speed, fmu.wheel_speed)
    assert fmu.metadata['rig.inverter_controller']['speed_controller'] == 'fmu'
    assert np.max(np.abs(pi.torque_ref)) > 10.0         # the loop acted
    assert pi.t_cmd.size == 20_000                      # the whole route, 1 ms ticks


def test_through_the_graph_the_fmu_run_is_the_composed_one(folder, route_runs):
    """The FMU in both inverter controller nodes of a graph: its bag is the composed runner's
    FMU run, message by message (0.3 s: the first reference step)."""
    from ev_rig.testing import assert_same_run, run_sil
    overlay = _overlay(folder, _mapping(folder), 'graph.controllers.yaml')
    fields = {'speed_controller': 'fmu', 'controller_overlays': str(overlay),
              'duration_s': 0.3}
    g = run_sil(folder / 'graph', through='graph', **fields)
    c = run_sil(folder / 'composed_short', **fields)
    assert_same_run(g.bag, c.bag)


def _not_an_fmu(folder: Path) -> str:
    (folder / 'text.fmu').write_text('not a zip')
    return 'text.fmu'


def _no_description(folder: Path) -> str:
    with zipfile.ZipFile(folder / 'empty.fmu', 'w') as z:
        z.writestr('readme.txt', 'no model description')
    return 'empty.fmu'


def _model_exchange(folder: Path) -> str:
    _build(folder / 'me.fmu', '--model-exchange-only')
    return 'me.fmu'


@pytest.mark.parametrize('make, changes, why', [
    (None, {'fmu': 'missing.fmu'}, 'fmu: FMU not found: '),
    (_not_an_fmu, {}, 'text.fmu is not an FMU (not a ZIP archive)'),
    (_no_description, {}, 'empty.fmu is not an FMU (no modelDescription.xml)'),
    (_model_exchange, {}, 'me.fmu offers no co-simulation interface (model exchange only)'),
    (None, {'output': 'torque'}, "mapping output: pi_speed.fmu has no variable 'torque'; "
                                 'its variables: fail_at_s, ki, kp'),
    (None, {'reference': 'kp'}, "mapping reference: 'kp' is a parameter Real; it must be a "
                                'Real input'),
    (None, {'parameters': {'kd': 1.0}}, "mapping parameters.kd: pi_speed.fmu has no "
                                        "variable 'kd'"),
    (None, {'torque_limit_n_m': None}, 'missing parameter torque_limit_n_m for FmuMapping'),
    (None, {'gain': 2.0}, 'unknown parameter gain for FmuMapping'),
])
def test_bad_input_is_named_before_the_run(folder, tmp_path, make, changes, why):
    shutil.copy(folder / 'pi_speed.fmu', tmp_path)
    if make is not None:
        changes = {**changes, 'fmu': make(tmp_path)}
    mapping = _mapping(tmp_path, **changes)
    from ev_rig.compose.scenario import Scenario, resolve
    with pytest.raises(ConfigError, match=None) as err:
        resolve(Scenario(speed_controller='fmu', duration_s=0.01,
                         controller_overlays=str(_overlay(tmp_path, mapping))))
    assert why in str(err.value)


def test_a_missing_mapping_is_one_line_from_the_launcher(tmp_path):
    """Through the graph launcher as a user starts it: exit 2, the line names the plug-in's
    key and the file, no traceback, no node started."""
    overlay = _overlay(tmp_path, tmp_path / 'nowhere.yaml')
    out = tmp_path / 'g.mcap'
    p = subprocess.run([sys.executable, '-m', 'ev_rig.graph', '--speed-controller', 'fmu',
                        '--controller-overlay', str(overlay), '--duration', '0.01',
                        '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert 'Traceback' not in p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert 'fmu: mapping file not found: ' in line and 'nowhere.yaml' in line, line
    assert not out.with_suffix('.logs').exists()
    # and without any mapping given: the plug-in's own parameter named
    p = subprocess.run([sys.executable, '-m', 'ev_rig.run', '--speed-controller', 'fmu',
                        '--duration', '0.01', '--out', str(out)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and 'plugins.fmu.mapping_file: give the mapping file' in p.stderr


def test_a_failing_do_step_is_a_named_fault_and_the_bag_says_where_it_ends(folder, tmp_path):
    """The unit's doStep fails from t = 0.2 s (its fail_at_s): the composed runner exits 3
    naming the FMU, the time and FMI's status; the bag holds the run up to it and is marked
    incomplete (its end named), never a bag that looks whole."""
    shutil.copy(folder / 'pi_speed.fmu', tmp_path)
    overlay = _overlay(tmp_path, _mapping(tmp_path, parameters={'fail_at_s': 0.2}))
    bag = tmp_path / 'fail.mcap'
    p = subprocess.run([sys.executable, '-m', 'ev_rig.run', '--speed-controller', 'fmu',
                        '--controller-overlay', str(overlay), '--duration', '0.5', '--quiet',
                        '--out', str(bag)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 3, p.stderr
    assert 'Traceback' not in p.stderr
    assert ('fault: speed fmu pi_speed.fmu: at t = 0.200000 s: fmi2DoStep failed with status '
            '3 (error)') in p.stderr, p.stderr
    problems = recording_problems(read_metadata(bag))
    assert problems and problems[0].startswith('the recording ends at t = 0.2'), problems


# --- an FMU as the switching law -------------------------------------------------------------

#: The six-step unit's sequence: f (Hz), the active share d of each sixth.
SIX_STEP = {'frequency_hz': 50.0, 'duty': 0.3}
#: Takahashi's vectors V0..V6 as (S_a, S_b, S_c).
VECTORS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1], [1, 0, 1]])


def _six_step(t_s: np.ndarray, torque_n_m: np.ndarray) -> np.ndarray:
    """The unit's law in closed form (examples/fmu/six_step.c), the same float operations."""
    p = t_s * SIX_STEP['frequency_hz']
    x = 6.0 * (p - np.floor(p))
    k = np.minimum(np.floor(x), 5.0).astype(int)
    k = np.where(torque_n_m < 0.0, (6 - k) % 6, k)
    return VECTORS[np.where(x - np.floor(x) < SIX_STEP['duty'], k + 1, 0)]


@pytest.fixture(scope='module')
def law_overlay(folder) -> Path:
    _build(folder / 'six_step.fmu', model='six_step')
    mapping = folder / 'six_step.map.yaml'
    mapping.write_text(yaml.safe_dump({
        'fmu': 'six_step.fmu',
        'inputs': {'t_s': 't_s', 'torque_ref_n_m': 'torque_reference_n_m_front'},
        'outputs': ['s_a', 's_b', 's_c'], 'parameters': SIX_STEP}))
    path = folder / 'law.controllers.yaml'
    path.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'plugins': {'fmu_law': {'mapping_file': str(mapping)}}}}}))
    return path


def test_an_fmu_switching_law_runs_in_the_controller_nodes(folder, law_overlay):
    """The six-step unit as both inverters' law, in the graph's switching exchange: every
    period's switch state the controllers sent is the closed form of that period's time and
    its tick's torque reference (both as recorded), and each law stepped once per period."""
    from ev_rig.testing import run_sil
    r = run_sil(folder / 'law', through='graph', exchange='switching',
                torque_controller='fmu_law', controller_overlays=str(law_overlay),
                duration_s=0.04)
    for side in ('left', 'right'):
        sw = r.topic(f'/inverter/{side}/switching')
        meas = r.topic(f'/inverter/{side}/measurement')
        cmd = r.topic(f'/inverter/{side}/command')
        at = {t: i for i, t in enumerate(meas.t_ns)}
        rows = [at[t] for t in sw.t_ns]
        t_s = meas.channel('t_s')[rows]
        tick = np.searchsorted(cmd.t_ns, sw.t_ns, side='right') - 1
        torque = cmd.channel('torque_reference_n_m_front')[tick]
        assert sw.t_ns.size == 40_000_000 // 50_000
        assert np.array_equal(sw.fields['position'], _six_step(t_s, torque))
        assert len(np.unique(sw.fields['position'], axis=0)) > 2      # it switched
    state = r.topic('/plant/state')
    # the law state at the run's end: one step per switching period
    assert state.channel('left_steps')[-1] == 40_000_000 // 50_000
    # analysed like any run; a law without DTC's state has no master share
    assert np.isnan(r.metrics.motors[0].master_fraction)


def test_a_switching_only_law_is_refused_where_the_plant_would_host_it(tmp_path, law_overlay):
    """The composed runner and the graph in tick exchange host the law in the plant's
    kernel, which an FMU law cannot run in: one named line, exit 2, before anything runs."""
    why = "torque controller 'fmu_law' runs only in the controller nodes"
    for entry in ('ev_rig.run', 'ev_rig.graph'):
        out = tmp_path / entry / 'x.mcap'
        p = subprocess.run([sys.executable, '-m', entry, '--torque-controller', 'fmu_law',
                            '--controller-overlay', str(law_overlay), '--duration', '0.01',
                            '--out', str(out)], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert why in p.stderr.strip().splitlines()[-1] and 'Traceback' not in p.stderr
        assert not out.exists() and not out.with_suffix('.logs').exists()


def test_a_sweep_runs_the_fmu_as_any_speed_controller(folder, tmp_path):
    """A sweep over speed_controller [pi, fmu] with the FMU's overlay in its base: both rows
    finish, with the same energy drawn to the last bit (the same run)."""
    import pyarrow.parquet as pq
    overlay = _overlay(folder, _mapping(folder), 'sweep.controllers.yaml')
    sweep = tmp_path / 'fmu_sweep.yaml'
    sweep.write_text(yaml.safe_dump({
        'base': {'duration_s': 0.3, 'controller_overlays': str(overlay)},
        'axes': {'speed_controller': ['pi', 'fmu']}}))
    p = subprocess.run([sys.executable, '-m', 'ev_rig.sweep', str(sweep), '--serial',
                        '--out', str(tmp_path / 'out')], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = pq.read_table(tmp_path / 'out' / 'results.parquet').to_pylist()
    assert [r['status'] for r in rows] == ['ok', 'ok']
    assert rows[0]['energy_drawn_j'] == rows[1]['energy_drawn_j'] > 0.0

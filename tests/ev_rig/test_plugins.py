"""Controllers as plug-ins (ev_common.plugins): the example package under examples/ installed
from its own pyproject.toml, outside the rig's sources, runs through the composed runner and
the graph (its own SIL tests, written with ev_rig.testing); a broken plug-in is named."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ev_common.plugins import speed_controllers, torque_controllers

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / 'examples' / 'ev_two_level_dtc'


def test_the_rigs_own_controllers_are_registered_as_plug_ins():
    assert set(torque_controllers()) >= {'dtc', 'dtfc', 'dtnc'}
    assert set(speed_controllers()) >= {'pi', 'fl', 'ann'}
    assert all(type(p).__module__ == 'ev_common.plugins' for p in torque_controllers().values())


def test_the_plant_does_not_import_the_controllers_package():
    """ev_plant declares only ev_common (package.xml): it finds laws through the registry."""
    sources = (ROOT / 'src' / 'ev_plant' / 'ev_plant').glob('*.py')
    assert not [p.name for p in sources if 'import ev_controllers' in p.read_text()
                or 'from ev_controllers' in p.read_text()]


def test_an_out_of_tree_package_runs_its_own_sil_tests(tmp_path):
    """pip installs the example (no edit of the rig, no network: --no-build-isolation uses
    the venv's setuptools) into a folder of its own on PYTHONPATH, so the venv stays as it
    was; the example's tests then run its law and speed controller through the composed
    runner and a graph run, with the rig's ``sil`` fixture."""
    import shutil
    target = tmp_path / 'site'
    # built from a copy: setuptools writes build/ and egg-info next to the sources
    source = tmp_path / 'src'
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns('build', '*.egg-info',
                                                                   '__pycache__'))
    subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps',
                    '--no-build-isolation', '--target', str(target), str(source)],
                   check=True, capture_output=True, timeout=300)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(target), *filter(None, [os.environ.get('PYTHONPATH')])]))
    p = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                        str(source / 'tests'), '--rootdir', str(tmp_path)],
                       capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert '5 passed' in p.stdout


def _entry_point(folder, dist: str, entry: str, group: str = 'ev_rig.torque_controllers',
                 **env) -> dict:
    """A distribution ``dist`` in ``folder`` (its dist-info only) that registers ``entry``
    (``name = module:OBJECT``, one per line) in ``group``; returns the environment of a process
    that sees it (``folder`` first on PYTHONPATH, with ``env``)."""
    info = folder / f'{dist}-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(f'[{group}]\n{entry}\n')
    return dict(os.environ, **env, PYTHONPATH=os.pathsep.join(
        [str(folder), *filter(None, [os.environ.get('PYTHONPATH')])]))


def test_a_broken_plug_in_is_named_and_breaks_only_its_runs(tmp_path):
    """An entry point whose object cannot be imported: a run that does not use it goes on and
    warns, naming the entry point and why; a run that names it stops with that error, exit 2
    (no traceback); ``python -m ev_common.plugins`` lists it as broken beside the others."""
    env = _entry_point(tmp_path, 'broken_plugin', 'broken = no_such_module:PLUGIN')
    named = "entry point 'broken' = 'no_such_module:PLUGIN'"
    for law, code in (('dtc', 0), ('broken', 2)):
        p = subprocess.run([sys.executable, '-m', 'ev_rig.run', '--duration', '0.01',
                            '--torque-controller', law, '--out', str(tmp_path / f'{law}.mcap'),
                            '--quiet'], capture_output=True, text=True, timeout=300, env=env)
        assert p.returncode == code, p.stderr
        assert named in p.stderr and 'cannot be loaded: ModuleNotFoundError' in p.stderr
        assert 'Traceback' not in p.stderr
    assert (tmp_path / 'dtc.mcap').is_file() and not (tmp_path / 'broken.mcap').exists()
    # the listing of what is installed names it too, beside the rig's own
    p = subprocess.run([sys.executable, '-m', 'ev_common.plugins'], capture_output=True,
                       text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    assert f'broken: BROKEN: {named}' in p.stdout
    from ev_common.plugins import torque_controllers
    for name, plugin in torque_controllers().items():
        assert f'  {name}: parameters {", ".join(plugin.param_names)};' in p.stdout
    assert all(f'  {n}\n' in p.stdout for n in ('pi', 'fl', 'ann'))


def test_a_plug_in_that_refuses_its_parameters_is_named_before_any_node_starts(tmp_path):
    """A plug-in whose ``make`` checks the controllers' parameters and refuses them: the graph
    launcher builds each law and loop before it starts a node, so the refusal is one named
    line, exit 2, in seconds, and the run's log folder (where the nodes would log) is not
    made; the composed runner names it alike."""
    (tmp_path / 'strict_law.py').write_text(
        'from ev_controllers import dtc\n'
        'from ev_controllers.plugins import torque_controller_plugin\n\n\n'
        'def make(params, ts_s, master_mode=None):\n'
        '    band = params.dtc.torque_band_n_m\n'
        '    if band > 0.1:\n'
        "        raise ValueError(f'strict needs dtc.torque_band_n_m <= 0.1 N m, got {band}')\n"
        '    return dtc.dtc(params.dtc, ts_s, master_mode)\n\n\n'
        'PLUGIN = torque_controller_plugin(dtc.PARAM_NAMES, dtc.STATE_NAMES, make)\n')
    env = _entry_point(tmp_path, 'strict_law', 'strict = strict_law:PLUGIN')
    want = ("error: torque controller 'strict' refuses its parameters: ValueError: strict "
            'needs dtc.torque_band_n_m <= 0.1 N m, got 0.5')
    for entry in ('ev_rig.graph', 'ev_rig.run'):
        out = tmp_path / entry / 'g.mcap'
        p = subprocess.run([sys.executable, '-m', entry, '--torque-controller', 'strict',
                            '--duration', '0.01', '--out', str(out)],
                           capture_output=True, text=True, timeout=120, env=env)
        assert p.returncode == 2, p.stderr
        assert p.stderr.strip().splitlines()[-1] == want, p.stderr
        assert not out.with_suffix('.logs').exists() and not out.exists()


def test_an_edited_helper_of_a_cached_plug_in_is_compiled_again(tmp_path):
    """A plug-in law module whose compiled function calls a compiled helper in another module
    of its package: after the helper is edited, a new process gets the new result (6.0, not
    the cached 3.0), though the law's own module did not change: the plug-in's cache folder
    is keyed on its package's sources."""
    pkg = tmp_path / 'cachetest_law'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    helper = pkg / 'helper.py'
    helper.write_text('from ev_common.jit import jit\n\n\n@jit\ndef gain():\n    return 3.0\n')
    (pkg / 'law.py').write_text(
        'from ev_common.jit import jit\n'
        'from ev_controllers import dtc\n'
        'from ev_controllers.plugins import torque_controller_plugin\n\n'
        'from cachetest_law.helper import gain\n\n\n'
        '@jit\ndef value():\n    return 2.0 * gain()\n\n\n'
        'PLUGIN = torque_controller_plugin(dtc.PARAM_NAMES, dtc.STATE_NAMES,\n'
        '                                  lambda p, ts, mode: dtc.dtc(p.dtc, ts, mode))\n')
    env = _entry_point(tmp_path, 'cachetest_law', 'cachetest = cachetest_law.law:PLUGIN',
                       NUMBA_CACHE_DIR=str(tmp_path / 'numba'))
    probe = ('from ev_common.plugins import torque_controller\n'
             "torque_controller('cachetest')\n"
             'import cachetest_law.law as law\n'
             'print(law.value(), law.value.stats.cache_hits)\n')
    got = []
    for text in (None, '6.0'):
        if text:
            helper.write_text(helper.read_text().replace('3.0', text))
        for _ in range(2):      # the second run of each version comes from the cache
            p = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                               timeout=120, env=env, cwd=tmp_path)
            assert p.returncode == 0, p.stderr[-2000:]
            got.append(p.stdout.split()[0])
    assert got == ['6.0', '6.0', '12.0', '12.0']
    assert len(list((tmp_path / 'numba' / 'plugins').iterdir())) == 2


#: A proportional speed law whose gain is its own parameter (plugins.pgain in the controllers
#: file), and the same law with parameters that break the contract (no description).
P_LAW = """\
import dataclasses

from ev_common.config import require
from ev_common.plugins import SpeedControllerPlugin


@dataclasses.dataclass(frozen=True)
class PParams:
    gain_n_m_s_per_rad: float = dataclasses.field(default=2.0, metadata={
        'description': 'the proportional gain (N m s/rad)'})

    def __post_init__(self):
        require(self.gain_n_m_s_per_rad > 0.0, 'gain_n_m_s_per_rad',
                f'must be > 0, got {self.gain_n_m_s_per_rad}')


@dataclasses.dataclass(frozen=True)
class Undescribed:
    gain_n_m_s_per_rad: float = 2.0


class P:
    def __init__(self, p, tc_s):
        self.k = p.speed_controller_params.gain_n_m_s_per_rad
        self.limit = p.speed_pi.torque_limit_n_m

    def step(self, omega_ref_rad_per_s, omega_rad_per_s):
        return min(max(self.k * (omega_ref_rad_per_s - omega_rad_per_s), -self.limit),
                   self.limit)


PLUGIN = SpeedControllerPlugin(P, lambda p: p.speed_pi.torque_limit_n_m, PParams)
BAD = SpeedControllerPlugin(P, lambda p: p.speed_pi.torque_limit_n_m, Undescribed)
"""


@pytest.fixture(scope='module')
def p_law(tmp_path_factory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp('p_law')
    (folder / 'p_law.py').write_text(P_LAW)
    return folder, _entry_point(folder, 'p_law', 'pgain = p_law:PLUGIN\npbad = p_law:BAD',
                                group='ev_rig.speed_controllers')


def _plugins_overlay(path: Path, plugins) -> Path:
    path.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'plugins': plugins}}}))
    return path


def test_a_plug_ins_own_parameters_are_swept_by_their_dotted_key(p_law):
    """A sweep over ``controller.plugins.pgain.gain_n_m_s_per_rad`` plus a run that leaves it
    out: each run's first tick with a reference (standstill, so w = 0) asks exactly
    u = k w* with the k of its run (2.0, the default, where the files say nothing), and the
    bag's metadata names that k."""
    folder, env = p_law
    sweep = folder / 'gain.yaml'
    sweep.write_text(yaml.safe_dump({
        'base': {'speed_controller': 'pgain', 'duration_s': 0.05}, 'record': 'ticks',
        'axes': {'controller.plugins.pgain.gain_n_m_s_per_rad': [1.0, 3.0]},
        'runs': [{'speed_controller': 'pgain'}]}))
    p = subprocess.run([sys.executable, '-m', 'ev_rig.sweep', str(sweep), '--serial',
                        '--out', str(folder / 'sweep')], capture_output=True, text=True,
                       timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    from ev_rig.analysis.metrics import load_run
    gains = []
    for bag in sorted((folder / 'sweep' / 'runs').glob('*/run.mcap')):
        d = load_run(bag)
        (k_plug,) = d.metadata['rig.inverter_controller']['plugins']['pgain'].values()
        k = int(np.argmax(d.wheel_ref[:, 0] > 0.0))
        assert d.wheel_ref[k, 0] > 0.0
        # the same floats multiplied in the same order: equal to the last bit
        assert d.torque_ref[k, 0] == k_plug * d.wheel_ref[k, 0], (bag, k_plug)
        gains.append(k_plug)
    assert sorted(gains) == [1.0, 2.0, 3.0]


@pytest.mark.parametrize('plugins, why', [
    ({'pgain': {'gain_n_m_s_per_rad': -1.0}}, 'plugins.pgain.gain_n_m_s_per_rad: must be > 0'),
    ({'pgain': {'gian': 1.0}}, 'unknown parameter plugins.pgain.gian for PParams'),
    ({'nosuch': {}}, 'plugins.nosuch: no plug-in of that name is registered'),
    ({'pi': {'kp': 1.0}}, "plugins.pi: the plug-in 'pi' declares no parameters"),
    ({'pgain': 3.0}, 'plugins.pgain: expected a mapping of its parameters, got 3.0'),
])
def test_a_bad_plug_in_section_is_named_before_any_node_starts(p_law, tmp_path, plugins, why):
    """A wrong value, an unknown key, a section for no plug-in, or for one without
    parameters: the graph launcher names it (exit 2, no traceback) before it starts a node,
    so the run's log folder is not made."""
    _folder, env = p_law
    overlay = _plugins_overlay(tmp_path / 'bad.controllers.yaml', plugins)
    out = tmp_path / 'g.mcap'
    p = subprocess.run([sys.executable, '-m', 'ev_rig.graph', '--speed-controller', 'pgain',
                        '--duration', '0.01', '--controller-overlay', str(overlay),
                        '--out', str(out)], capture_output=True, text=True, timeout=120,
                       env=env)
    assert p.returncode == 2, p.stderr
    assert why in p.stderr.strip().splitlines()[-1], p.stderr
    assert 'Traceback' not in p.stderr
    assert not out.with_suffix('.logs').exists() and not out.exists()


def test_the_listing_shows_a_plug_ins_parameters_and_refuses_undescribed_ones(p_law):
    """``python -m ev_common.plugins`` lists each parameter with its default and description;
    parameters without a description make the plug-in broken, named with the field."""
    _folder, env = p_law
    p = subprocess.run([sys.executable, '-m', 'ev_common.plugins'], capture_output=True,
                       text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    assert ('  pgain\n    its parameters (plugins.pgain in the controllers file):\n'
            '      gain_n_m_s_per_rad = 2.0: the proportional gain (N m s/rad)\n') in p.stdout
    (line,) = [x for x in p.stdout.splitlines() if x.startswith('  pbad: BROKEN: ')]
    assert line.endswith(": its params field 'gain_n_m_s_per_rad' has no description "
                         '(metadata={"description": ...})'), line

"""Controllers as plug-ins (ev_common.plugins): the example package under examples/ installed
from its own pyproject.toml, outside the rig's sources, runs through the composed runner and
the graph (its own SIL tests, written with ev_rig.testing); a broken plug-in is named."""
import os
import subprocess
import sys
from pathlib import Path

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
    assert '4 passed' in p.stdout


def _entry_point(folder, dist: str, entry: str, **env) -> dict:
    """A distribution ``dist`` in ``folder`` (its dist-info only) that registers ``entry``
    (``name = module:OBJECT``) as a torque controller; returns the environment of a process
    that sees it (``folder`` first on PYTHONPATH, with ``env``)."""
    info = folder / f'{dist}-0.1.dist-info'
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n')
    (info / 'entry_points.txt').write_text(f'[ev_rig.torque_controllers]\n{entry}\n')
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

"""The command-line vocabulary (ev_rig.cli): the same flag for the same thing on every entry
point, the old spellings still accepted, and the controller overlay layered where it says."""
import contextlib
import io
import os

import pytest

from ev_rig import cli

#: Each entry point and the flags of the vocabulary it takes.
ENTRY_POINTS = {
    'ev_rig.run': ('--scenario', '--route', '--mechanics', '--duration', '--torque-controller',
                   '--speed-controller', '--master-strategy', '--plant-params',
                   '--plant-overlay', '--controller-params', '--controller-overlay', '--out',
                   '--live'),
    'ev_rig.graph': ('--scenario', '--route', '--mechanics', '--duration',
                     '--torque-controller', '--speed-controller', '--master-strategy',
                     '--plant-params', '--plant-overlay', '--controller-params',
                     '--controller-overlay', '--out', '--live'),
    'ev_rig.compare': ('--scenario', '--torque-controller', '--speed-controller',
                       '--plant-params', '--controller-params', '--controller-overlay',
                       '--out'),
    'ev_rig.wltp': ('--route', '--controller-pairs', '--duration', '--plant-params',
                    '--controller-overlay', '--out'),
    'ev_rig.vmsc': ('--torque-controller', '--speed-controller', '--master-strategy',
                    '--plant-overlay', '--controller-overlay', '--out'),
}


def _help(module: str) -> str:
    """The --help of ``python -m <module>`` (the graph's command is its package's __main__,
    which calls the launcher's main)."""
    import importlib
    main = importlib.import_module('ev_rig.graph.launcher' if module == 'ev_rig.graph'
                                   else module).main
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        main(['--help'])
    return out.getvalue()


@pytest.mark.parametrize('module', sorted(ENTRY_POINTS))
def test_every_entry_point_speaks_the_vocabulary(module):
    """Each entry point's --help lists its flags of the vocabulary, and every old spelling it
    accepts is named there as such."""
    text = _help(module)
    for flag in ENTRY_POINTS[module]:
        assert flag in text, (module, flag)
    for flag, old in cli.ALIASES.items():
        if flag in ENTRY_POINTS[module]:
            for o in old:
                assert f'{o}: the old spelling' in ' '.join(text.split()), (module, o)


def test_the_old_spellings_mean_the_new_flags():
    import argparse
    ap = argparse.ArgumentParser()
    cli.add(ap, 'torque-controller', 'speed-controller', 'controller-pairs', 'master-strategy',
            lists=True)
    new = ap.parse_args(['--torque-controller', 'dtc,dtfc', '--speed-controller', 'pi',
                         '--controller-pairs', 'dtc:pi', '--master-strategy', 'vmsc'])
    old = ap.parse_args(['--torque', 'dtc,dtfc', '--speed', 'pi', '--combos', 'dtc:pi',
                         '--strategies', 'vmsc'])
    assert vars(new) == vars(old)
    with pytest.raises(SystemExit), contextlib.redirect_stderr(io.StringIO()):
        ap.parse_args(['--controller-pairs', 'dtc:nope'])


def test_the_controller_overlay_is_layered_over_the_files_in_force(tmp_path):
    """--controller-overlay goes over the defaults of the run's mechanics (the vehicle overlay
    included) or over --controller-params; the parameter it sets is the one the run uses."""
    from ev_common.config import config_dir
    from ev_rig.compose.scenario import Scenario, resolve
    overlay = tmp_path / 'band.yaml'
    overlay.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                       '      torque_band_n_m: 2.5\n')
    r = resolve(Scenario(mechanics='vehicle', controller_overlays=str(overlay)))
    files = r.controllers_files.split(os.pathsep)
    assert [os.path.basename(f) for f in files] == ['controllers.yaml',
                                                    'controllers_vehicle.yaml', 'band.yaml']
    assert r.controller.dtc.torque_band_n_m == 2.5
    assert r.controller.speed_pi.torque_limit_n_m == 250.0        # the vehicle overlay's
    own = str(config_dir() / 'controllers.yaml')
    r = resolve(Scenario(controllers_file=own, controller_overlays=str(overlay)))
    assert r.controllers_files.split(os.pathsep) == [own, str(overlay)]


def test_the_plant_overlay_is_layered_over_a_scenarios_own_files():
    """--plant-overlay goes over the plant files in force: a scenario's own overlay (the hot
    rl motor's rotor resistance) stays, and the overlay's magnetising curve is every motor's."""
    from ev_common.config import config_dir
    from ev_rig.compose.scenario import Scenario, load_scenario, resolve
    sat = str(config_dir() / 'saturation.plant.yaml')
    r = resolve(load_scenario('hot_rl_motor').with_plant_overlay(sat))
    assert r.plant.motors[2].r_r_ohm == 0.28665
    assert all(m.saturates for m in r.plant.motors)
    assert [os.path.basename(f) for f in r.scenario.plant_params_file.split(os.pathsep)] == [
        'plant.yaml', 'hot_rl_motor.plant.yaml', 'saturation.plant.yaml']
    plain = resolve(Scenario().with_plant_overlay(sat))
    assert [os.path.basename(f) for f in plain.scenario.plant_params_file.split(os.pathsep)] \
        == ['plant.yaml', 'saturation.plant.yaml']

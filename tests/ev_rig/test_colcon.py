"""`colcon build` of ros2_ws with the pip-installed ROS: every package builds, and the install
has what `ros2 run` and ament_index look for."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

WS = Path(__file__).resolve().parents[2] / 'ros2_ws'
EXECUTABLES = {'ev_plant': ['plant_node'], 'ev_driver': ['driver_node'],
               'ev_controllers': ['differential_node', 'inverter_controller_node'],
               'ev_rig': ['recorder_node', 'replay_node'], 'ev_common': []}


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    colcon = shutil.which('colcon') or str(Path(sys.executable).parent / 'colcon')
    base = tmp_path_factory.mktemp('colcon')
    r = subprocess.run([colcon, '--log-base', str(base / 'log'), 'build', '--base-paths', 'src',
                        '--build-base', str(base / 'build'), '--install-base',
                        str(base / 'install')], cwd=WS, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Summary: 5 packages finished' in r.stdout
    return base / 'install'


@pytest.mark.parametrize('pkg', sorted(EXECUTABLES))
def test_package_installs_its_executables_and_markers(install, pkg):
    for exe in EXECUTABLES[pkg]:
        assert (install / pkg / 'lib' / pkg / exe).is_file(), exe
    assert (install / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / pkg).is_file()
    assert (install / pkg / 'share' / pkg / 'package.xml').is_file()


def test_driver_data_is_installed(install):
    site = next((install / 'ev_driver' / 'lib').glob('python3*/site-packages'))
    data = site / 'ev_driver' / 'data'
    assert (data / 'paper_route.yaml').is_file() and (data / 'wltc_class3b.csv').is_file()


def test_installed_entry_point_runs(install):
    """The installed plant_node starts and stops with a named error on a bad parameter file
    (a quick way to run it without a graph)."""
    bad = install.parent / 'bad.yaml'
    bad.write_text('plant:\n  ros__parameters:\n    motor: {r_s: 1.0}\n')
    r = subprocess.run([str(install / 'ev_plant' / 'lib' / 'ev_plant' / 'plant_node'),
                        '--ros-args', '--params-file', str(bad)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and 'unknown parameter motor.r_s' in r.stderr

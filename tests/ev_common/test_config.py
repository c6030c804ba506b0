"""Layered parameter files: later files override earlier ones key by key, as repeated
--params-file arguments do for a ROS 2 node; errors name every file of the set."""
import os
from pathlib import Path

import pytest
import yaml

from ev_common.config import ConfigError, merge_params, params_files
from ev_controllers.params import load_inverter_controller_params

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'


def test_merge_replaces_leaves_and_keeps_siblings():
    base = {'a': {'x': 1, 'y': 2}, 'b': 3}
    assert merge_params(base, {'a': {'y': 5}, 'c': 4}) == {'a': {'x': 1, 'y': 5}, 'b': 3, 'c': 4}
    assert base == {'a': {'x': 1, 'y': 2}, 'b': 3}      # not modified


def test_path_lists_split_on_the_path_separator():
    assert params_files(f'a.yaml{os.pathsep}b.yaml') == [Path('a.yaml'), Path('b.yaml')]
    assert params_files(['a.yaml']) == [Path('a.yaml')]
    with pytest.raises(ConfigError, match='no parameter file'):
        params_files('')


def test_overlay_overrides_only_its_keys(tmp_path):
    overlay = tmp_path / 'o.yaml'
    overlay.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'speed_pi': {'kp_n_m_s_per_rad': 99.0}}}}))
    base = load_inverter_controller_params(CONFIG / 'controllers.yaml')
    got = load_inverter_controller_params(f'{CONFIG / "controllers.yaml"}{os.pathsep}{overlay}')
    assert got.speed_pi.kp_n_m_s_per_rad == 99.0
    assert got.speed_pi.ki_n_m_per_rad == base.speed_pi.ki_n_m_per_rad
    assert got.dtc == base.dtc


def test_an_overlay_with_a_wrong_key_is_named_with_its_files(tmp_path):
    overlay = tmp_path / 'o.yaml'
    overlay.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'speed_pi': {'kp': 1.0}}}}))
    with pytest.raises(ConfigError, match=r'controllers.yaml \+ .*o.yaml: unknown parameter '
                                          r'speed_pi.kp'):
        load_inverter_controller_params(f'{CONFIG / "controllers.yaml"}{os.pathsep}{overlay}')

"""Bad input gets an error that names the field; the rig's parameter file loads."""
import dataclasses
from pathlib import Path

import pytest
import yaml

from ev_common.config import ConfigError
from ev_plant.params import SimParams, default_plant_params_file, load_plant_params


def write_variant(tmp_path: Path, edit) -> Path:
    doc = yaml.safe_load(default_plant_params_file().read_text())
    edit(doc['plant']['ros__parameters'])
    path = tmp_path / 'plant.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_default_file_loads(params):
    assert params.sim.h_s <= params.sim.ts_s
    assert params.motor.sigma == pytest.approx(
        1 - params.motor.l_m_h ** 2 / (params.motor.l_s_h * params.motor.l_r_h))


@pytest.mark.parametrize('edit,named', [
    (lambda d: d['motor'].update(r_s_ohm=-0.2), 'r_s_ohm'),
    (lambda d: d['motor'].update(l_m_h=0.07), 'l_m_h'),
    (lambda d: d['sim'].update(h_s=1e-4), 'h_s'),
    (lambda d: d['sim'].update(h_s=3e-5), 'h_s'),           # does not divide ts_s
    (lambda d: d['motor'].update(r_s_ohmm=0.2), 'motor.r_s_ohmm'),   # misspelt
    (lambda d: d.update(gearbox={'ratio': 2}), 'gearbox'),           # unknown section
    (lambda d: d['vehicle'].pop('mass_kg'), 'vehicle.mass_kg'),      # missing
    (lambda d: d['vehicle'].update(mass_kg='heavy'), 'vehicle.mass_kg'),
    (lambda d: d['sim'].update(mechanics='quarter_car'), 'mechanics'),
    (lambda d: d['battery'].update(ocv_v=[500.0, 600.0]), 'ocv_v'),
    (lambda d: d['motor'].update(pole_pairs=2.5), 'motor.pole_pairs'),
])
def test_bad_value_is_named(tmp_path, edit, named):
    with pytest.raises(ConfigError, match=named.replace('.', r'\.')):
        load_plant_params(write_variant(tmp_path, edit))


def test_nan_in_yaml_is_rejected(tmp_path):
    path = write_variant(tmp_path, lambda d: d['motor'].update(r_r_ohm=float('nan')))
    with pytest.raises(ConfigError, match='motor.r_r_ohm'):
        load_plant_params(path)


def test_missing_file_and_missing_node_section(tmp_path):
    with pytest.raises(ConfigError, match='not found'):
        load_plant_params(tmp_path / 'nope.yaml')
    path = tmp_path / 'other.yaml'
    path.write_text('driver:\n  ros__parameters: {}\n')
    with pytest.raises(ConfigError, match="no section for node 'plant'"):
        load_plant_params(path)


def test_dataclass_validation_names_field_directly(params):
    with pytest.raises(ConfigError, match='l_m_h'):
        dataclasses.replace(params.motor, l_m_h=params.motor.l_s_h)
    with pytest.raises(ConfigError, match='h_s'):
        SimParams(tv_s=1e-2, tc_s=1e-3, ts_s=5e-5, h_s=6e-5, mechanics='vehicle')
    # the vehicle period holds a whole number of ticks
    with pytest.raises(ConfigError, match='tc_s.*must divide tv_s'):
        SimParams(tv_s=1e-2, tc_s=3e-3, ts_s=5e-5, h_s=5e-5, mechanics='vehicle')

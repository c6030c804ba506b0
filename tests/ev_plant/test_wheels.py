"""Per-wheel parameters: a motor override or a tyre radius reaches the kernel for its wheel
only, bad per-wheel keys are named, and unequal radii give unequal road loads."""
import math
import os

import numpy as np
import pytest

from ev_common.config import ConfigError
from ev_common.topics import SURFACE_NAMES
from ev_plant.host import PlantHost
from ev_plant.layout import MP_RR, MP_RR_REF, MP_RW, OMEGA_W, RD_TYRE
from ev_plant.mechanics import SURFACES
from ev_plant.params import default_plant_params_file, load_plant_params
from ev_plant.plant import Plant


def overlay(tmp_path, text: str) -> str:
    """plant.yaml with an overlay (a second --params-file) holding ``text`` under
    ros__parameters, as a layered path."""
    path = tmp_path / 'overlay.yaml'
    body = ''.join(f'    {line}\n' for line in text.strip().splitlines())
    path.write_text(f'plant:\n  ros__parameters:\n{body}')
    return f'{default_plant_params_file()}{os.pathsep}{path}'


def test_overrides_reach_only_their_wheel(tmp_path, params):
    p = load_plant_params(overlay(tmp_path, '''
wheels:
  rl:
    motor: {r_r_ohm: 0.28665}
  rr:
    wheel_radius_m: 0.3136'''))
    changed = Plant(p)._mp != Plant(params)._mp
    # the rl motor's rotor resistance, and the thermal network's reference copy of it
    assert sorted(zip(*np.nonzero(changed))) == [(2, MP_RR), (2, MP_RR_REF), (3, MP_RW)]
    assert Plant(p)._mp[2, MP_RR] == 0.28665 and Plant(p)._mp[3, MP_RW] == 0.3136
    assert p.motors[2].r_r_ohm == 0.28665 and p.motors[0] == params.motor
    assert p.wheel_radii_m == (0.32, 0.32, 0.32, 0.3136)
    assert not p.equal_wheels and params.equal_wheels


@pytest.mark.parametrize('text,message', [
    ('wheels:\n  rx:\n    wheel_radius_m: 0.3', r'unknown parameter wheels\.rx'),
    ('wheels:\n  rl:\n    motor: {r_q_ohm: 0.3}', r'unknown parameter wheels\.rl\.motor\.r_q_ohm'),
    ('wheels:\n  rl:\n    motor: {l_m_h: 0.07}', r'wheels\.rl\.motor: l_m_h: must be < l_s_h'),
    ('wheels:\n  fr:\n    wheel_radius_m: -0.3', r'wheels\.fr\.wheel_radius_m: must be > 0'),
    ('wheels:\n  fr:\n    motor: {j_kg_m2: fast}',
     r'wheels\.fr\.motor\.j_kg_m2: expected a number'),
])
def test_bad_per_wheel_keys_are_named(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_plant_params(overlay(tmp_path, text))


def test_a_per_wheel_surface_reaches_only_its_wheel(params):
    host = PlantHost(params, lambda name: None)
    ice = SURFACE_NAMES.index('ice')
    road = host.road([10.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(ice), 0.0]).packed   # rl on ice
    tyres = road[RD_TYRE:RD_TYRE + 16].reshape(4, 4)
    default = (params.tyre.b, params.tyre.c, params.tyre.d, params.tyre.e)
    np.testing.assert_array_equal(tyres, [default, default, SURFACES['ice'], default])


def test_a_bad_surface_index_names_the_wheel(params):
    host = PlantHost(params, lambda name: None)
    with pytest.raises(Exception, match='surface_index_fr 9.0 is not one of'):
        host.road([10.0, 0.0, 0.0, 0.0, 0.0, 9.0, 0.0, 0.0])


def test_a_smaller_tyre_carries_a_smaller_load_in_motor_only(tmp_path, params):
    """motor_only: T_load,i = R_i (F_rr + F_wind + F_g) / 4 at the wheel's surface speed
    R_i omega_i (docs/plant.md). Coasting with the inverters off from the same ground speed
    v, the rr wheel (R 2 % smaller, so omega 2 % higher) decelerates by the closed form
    d omega / dt = -(f omega + R (F_rr + F_aero(v)) / 4) / J_eq, with the same v for all."""
    from ev_plant.mechanics import G
    from ev_plant.plant import RoadInput
    p = load_plant_params(overlay(tmp_path, 'wheels:\n  rr:\n    wheel_radius_m: 0.3136'))
    plant = Plant(p)
    v = 20.0
    plant.set_speed(v)
    w0 = plant.wheel_speeds_rad_per_s()
    np.testing.assert_allclose(w0 * np.array(p.wheel_radii_m), v, rtol=1e-15)
    dt = 1e-3
    plant.hold_vector(RoadInput.flat(p.tyre), dt)
    decel = (w0 - plant.wheel_speeds_rad_per_s()) / dt
    veh, m = p.vehicle, p.motor
    j_eq = veh.wheel_inertia_kg_m2 + m.j_kg_m2
    for i, r in enumerate(p.wheel_radii_m):
        f_rr = veh.rolling_resistance_coefficient * veh.mass_kg * G * math.tanh(1e9)
        f_aero = 0.5 * veh.air_density_kg_per_m3 * veh.frontal_area_m2 \
            * veh.drag_coefficient * v * v
        expected = (m.friction_n_m_s_per_rad * w0[i] + r * (f_rr + f_aero) / 4) / j_eq
        # 2e-3: over 1 ms the speed (and so aero and friction) changes by ~1e-4 relative, and
        # the unmagnetised motors' torque is 0; a shared radius would be off by 2 % on rr
        assert decel[i] == pytest.approx(expected, rel=2e-3), i
    assert decel[3] < decel[0] * 0.99
    assert plant.state[OMEGA_W + 3] > plant.state[OMEGA_W]


def test_the_analysis_reads_the_radii_of_old_and_new_bags():
    """A bag from before per-wheel overrides has no ``wheels`` in its plant metadata: every
    wheel has the vehicle's radius; an override (or a null one, as new bags write) is read."""
    from ev_rig.analysis.metrics import wheel_radii_m
    old = {'vehicle': {'wheel_radius_m': 0.32}}
    assert wheel_radii_m(old) == (0.32,) * 4
    new = {'vehicle': {'wheel_radius_m': 0.32},
           'wheels': {'fl': {'wheel_radius_m': None}, 'rr': {'wheel_radius_m': 0.3136}}}
    assert wheel_radii_m(new) == (0.32, 0.32, 0.32, 0.3136)

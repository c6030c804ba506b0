"""WLTP in vehicle mode: the GTR 15 tolerance, the energy balance from the bag, the road-load
cross-check, friction brakes beyond regeneration, and the vehicle overlay of the controllers."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from ev_rig.analysis.metrics import analyze
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'
SLICE_S = 90.0


@pytest.fixture(scope='module')
def wltc_slice(tmp_path_factory):
    """The first 90 s of WLTC 3b (idle, two accelerations to 25 and 36 km/h, stops)."""
    path = tmp_path_factory.mktemp('wltp') / 'slice.mcap'
    r = resolve(Scenario(route='wltc_class3b', mechanics='vehicle', duration_s=SLICE_S))
    run(r, path, progress=False)
    return analyze(path)


def test_wltc_slice_stays_inside_the_gtr15_band(wltc_slice):
    m, _d = wltc_slice
    assert m.speed_band.startswith('GTR 15')
    assert m.vehicle_speed_excursions == ()
    # and it is not trivially inside: the car really drove the trace (distance within 1 %
    # of the trace's own 90 s distance, 586.4 m; the car lags by a fraction of a second)
    assert m.distance_m == pytest.approx(586.4, rel=0.01)


def test_energy_balance_from_the_bag_closes(wltc_slice):
    """cells = losses + tractive work + stored energy within 0.5 % of the cells' energy (the
    issue's bound; observed ~0.02 %: RK4 at h = Ts, and the per-tick state channels)."""
    m, _d = wltc_slice
    e = m.energy
    assert e.chemical_j > 0.0 and e.copper_loss_j > 0.0 and e.road_work_j > 0.0
    assert abs(e.residual_j) < 0.005 * e.chemical_j
    # the terminals deliver the cells' energy less the battery's resistive loss
    assert e.net_j == pytest.approx(e.chemical_j - e.battery_loss_j, rel=1e-6)
    # the phase split adds up to the whole (the slice is all in the Low phase)
    assert [p.name for p in m.energy_by_phase] == ['Low']
    assert m.energy_by_phase[0].net_j == pytest.approx(e.net_j, rel=1e-12)


def test_tractive_work_matches_the_closed_form_road_load(wltc_slice):
    """Simulated road load + grade + body kinetic energy against the trace's closed-form
    road-load integral (ev_rig.analysis.energy.road_load_work), within 1 % (the issue's bound): the
    difference is what the car did not follow of the trace (within the tolerance band) and
    the rolling resistance's smooth start below 0.15 m/s."""
    m, _d = wltc_slice
    sim, closed = m.tractive_check_j
    assert sim == pytest.approx(closed, rel=0.01)


def test_friction_brakes_take_only_what_regeneration_cannot(tmp_path):
    """A 40 -> 0 km/h stop in 1.5 s (7.4 m/s2) needs 11.4 kN; the four motors at their
    250 N m limit give 3.1 kN. The brakes must take the rest, and only while the motors are at
    their regeneration limit (series blending); their energy is a loss in the balance."""
    route = tmp_path / 'stop.yaml'
    route.write_text('''name: stop
description: accelerate, hold, hard stop
phases:
  - {name: up, t_end_s: 8.0, speed_km_per_h: 40.0, speed_ramp_s: 8.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: hold, t_end_s: 10.0, speed_km_per_h: 40.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: stop, t_end_s: 13.0, speed_km_per_h: 0.0, speed_ramp_s: 1.5,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
''')
    r = resolve(Scenario(route=str(route), mechanics='vehicle'))
    limit = r.controller.speed_torque_limit_n_m
    path = run(r, tmp_path / 'stop.mcap', progress=False).bag_path
    m, d = analyze(path)
    braking = d.brake_torque > 0.0
    assert braking.any()
    # series blending: a brake torque only with the motor at -T_max
    assert np.all(d.torque_ref[braking] == -limit)
    # the deceleration beyond the motors' share: the car stops within ~2 s of the demand
    vx = d.state['vx_m_per_s']
    t = d.t_plant
    assert vx[np.searchsorted(t, 12.0)] < 0.5 / 3.6
    decel = -np.diff(vx) / np.diff(t)
    motors_only = 4 * limit / r.plant.vehicle.wheel_radius_m / r.plant.vehicle.mass_kg
    assert decel.max() > 2.0 * motors_only
    e = m.energy
    assert e.brake_loss_j > 0.1 * e.returned_j
    assert abs(e.residual_j) < 0.005 * e.chemical_j


def test_the_vehicle_overlay_is_layered_only_in_vehicle_mode():
    """controllers_vehicle.yaml overrides the speed loops in vehicle mode, nothing else; an
    explicit controllers file replaces the default layering. The expected values are read
    from the two YAML files directly."""
    def section(name):
        return yaml.safe_load((CONFIG / name).read_text())['/**/inverter_controller'][
            'ros__parameters']
    base = resolve(Scenario(mechanics='motor_only'))
    veh = resolve(Scenario(mechanics='vehicle'))
    assert base.controller.speed_pi.kp_n_m_s_per_rad == \
        section('controllers.yaml')['speed_pi']['kp_n_m_s_per_rad']
    overlay = section('controllers_vehicle.yaml')
    assert veh.controller.speed_pi.kp_n_m_s_per_rad == overlay['speed_pi']['kp_n_m_s_per_rad']
    assert veh.controller.speed_fl.output_scale_n_m == overlay['speed_fl']['output_scale_n_m']
    # keys the overlay does not name keep the base file's values
    assert 'dtc' not in overlay and 'surface_file' not in overlay['speed_fl']
    assert veh.controller.speed_fl.surface_file == base.controller.speed_fl.surface_file
    assert veh.controller.dtc == base.controller.dtc
    assert base.controller.friction_brake.torque_limit_n_m == 0.0
    only = resolve(Scenario(mechanics='vehicle', controllers_file=str(CONFIG /
                                                                      'controllers.yaml')))
    assert only.controller == base.controller
    assert veh.metadata()['rig.scenario']['yaml'].count('controllers_vehicle.yaml') == 1

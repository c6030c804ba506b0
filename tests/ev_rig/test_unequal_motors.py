"""Two different motors on one inverter (unequal motors and master strategies): the
equivalent circuit of each motor at its own slip, VMSC's master rule tick by tick, what each
master strategy pins, and the shipped scenarios and study."""
import os

import numpy as np
import pytest

from ev_common.switching import VECTOR_SWITCHES
from ev_controllers.dtc import NO_MASTER
from ev_controllers.params import MASTER_STRATEGIES
from ev_plant.params import default_plant_params_file
from ev_rig.analysis.metrics import load_run
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, load_scenario, resolve, scenarios_dir

HOT_RL = f'{default_plant_params_file()}{os.pathsep}{scenarios_dir() / "hot_rl_motor.plant.yaml"}'
STEADY_ROUTE = '''name: steady_grade
description: ramp to 40 km/h in 1 s, then hold it on an 8 % grade
phases:
  - {name: start, t_end_s: 1.0, speed_km_per_h: 40.0, speed_ramp_s: 1.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: hold, t_end_s: 3.0, speed_km_per_h: 40.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 8.0, surface: default}
'''


def circuit_torque(m, v1_v: float, w_e: float, w_m: float, r_r_ohm: float) -> float:
    """Steady-state torque of the T-equivalent circuit (N m) for a stator voltage phasor of
    peak |V1| at stator frequency w_e and shaft speed w_m, in the synchronous frame:

        V1 = (R_s + j w_e L_s) I_s + j w_e L_m I_r,   0 = j w_sl L_m I_s + (R_r + j w_sl L_r) I_r

    w_sl = w_e - p w_m, psi_s = L_s I_s + L_m I_r, T = 3/2 p Im(conj(psi_s) I_s)
    (amplitude-invariant alpha-beta, the plant's convention)."""
    w_sl = w_e - m.pole_pairs * w_m
    a = np.array([[m.r_s_ohm + 1j * w_e * m.l_s_h, 1j * w_e * m.l_m_h],
                  [1j * w_sl * m.l_m_h, r_r_ohm + 1j * w_sl * m.l_r_h]])
    i_s, i_r = np.linalg.solve(a, [v1_v, 0.0])
    psi_s = m.l_s_h * i_s + m.l_m_h * i_r
    return float(1.5 * m.pole_pairs * np.imag(np.conj(psi_s) * i_s))


@pytest.fixture(scope='module')
def steady_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp('steady')
    route = d / 'steady_grade.yaml'
    route.write_text(STEADY_ROUTE)
    r = resolve(Scenario(route=str(route), mechanics='motor_only', plant_params_file=HOT_RL))
    return r, run(r, d / 'steady.mcap', progress=False).bag_path


def test_each_motor_follows_its_own_equivalent_circuit(steady_bag):
    """The hot rl motor (R_r +30 %) and the fl motor share the left inverter's vector; held
    at 40 km/h on an 8 % grade (~113 N m each), each motor's mean torque equals its own
    circuit torque at its own slip for the fundamental voltage the inverter applies.

    V1 is the fundamental of the applied vector sequence over a whole number of electrical
    periods of the last 1.4 s: v_k = vector_k (2/3 V_dc) with V_dc the mean of the bus over
    period k (trapezoid of the capacitor voltage at its ends), integrated exactly over the
    held period. Tolerance 0.5 %: observed 0.06 %; what remains is the harmonic torques of the
    non-sinusoidal supply and the trapezoid. A bus voltage sampled only at the period starts
    is correlated with the vector and overstates V1 by ~1 % (2 % of torque), which is why the
    trapezoid is used."""
    r, bag = steady_bag
    d = load_run(bag)
    t = d.sample('t_s')
    ts = r.plant.sim.ts_s
    v_bus = d.sample('v_dc_v')
    sel = np.flatnonzero(t >= 1.6)[:-1]       # the last row has no successor for the mean
    for side, (wheels, column) in {'left': (('fl', 'rl'), 'vector_left'),
                                   'right': (('fr', 'rr'), 'vector_right')}.items():
        tt = t[sel]
        ang = np.unwrap(np.arctan2(d.sample(f'psi_s_beta_wb_{wheels[0]}')[sel],
                                   d.sample(f'psi_s_alpha_wb_{wheels[0]}')[sel]))
        w_e = np.polyfit(tt, ang, 1)[0]
        n_periods = int((tt[-1] + ts - tt[0]) * w_e / (2 * np.pi))
        rows = sel[tt < tt[0] + n_periods * 2 * np.pi / w_e - 0.5 * ts]
        tt = t[rows]
        s = VECTOR_SWITCHES[d.sample(column)[rows].astype(int)]
        v_dc = 0.5 * (v_bus[rows] + v_bus[rows + 1])
        v = v_dc * ((2 * s[:, 0] - s[:, 1] - s[:, 2]) / 3 + 1j * (s[:, 1] - s[:, 2]) / np.sqrt(3))
        held = np.exp(-1j * w_e * tt) * (1 - np.exp(-1j * w_e * ts)) / (1j * w_e)
        v1 = abs(np.sum(v * held) / (len(rows) * ts))
        for w in wheels:
            m = r.plant.motors[('fl', 'fr', 'rl', 'rr').index(w)]
            w_m = float(np.mean(d.sample(f'omega_m_rad_per_s_{w}')[rows]))
            torque = float(np.mean(d.sample(f'torque_n_m_{w}')[rows]))
            assert torque > 80.0, (side, w)           # really loaded by the grade
            assert torque == pytest.approx(circuit_torque(m, v1, w_e, w_m, m.r_r_ohm),
                                           rel=5e-3), (side, w)
            if w == 'rl':
                # the check tells the motors apart: with the cool motor's R_r the circuit
                # misses the hot motor's torque by far more than the tolerance
                cool = r.plant.motors[0].r_r_ohm
                assert abs(circuit_torque(m, v1, w_e, w_m, cool) / torque - 1) > 0.1


def test_the_hot_motor_slips_by_its_rotor_resistance(steady_bag):
    """At (nearly) equal torque and flux, slip frequency is proportional to R_r
    (omega_sl = T R_r / (3/2 p psi_r^2) at small slip): rl slips 1.3x fl. Tolerance 2 %: the
    two torques differ by ~0.4 % and the rotor fluxes by ~0.1 % (observed ratio 1.294)."""
    r, bag = steady_bag
    d = load_run(bag)
    t = d.sample('t_s')
    sel = t >= 1.6
    ang = np.unwrap(np.arctan2(d.sample('psi_s_beta_wb_fl')[sel],
                               d.sample('psi_s_alpha_wb_fl')[sel]))
    w_e = np.polyfit(t[sel], ang, 1)[0]
    slip = {w: w_e - 2 * np.mean(d.sample(f'omega_m_rad_per_s_{w}')[sel]) for w in ('fl', 'rl')}
    assert slip['rl'] / slip['fl'] == pytest.approx(1.3, rel=0.02)


@pytest.fixture(scope='module')
def hot_bags(tmp_path_factory):
    """Scenario a, the first 6 s (the start, the straight and the first step), per
    strategy."""
    d = tmp_path_factory.mktemp('hot')
    bags = {}
    for strategy in MASTER_STRATEGIES:
        r = resolve(load_scenario('hot_rl_motor').replace(master_strategy=strategy,
                                                          duration_s=6.0, recording='ticks'))
        bags[strategy] = run(r, d / f'{strategy}.mcap', progress=False).bag_path
    return bags


def test_vmsc_master_is_the_lower_torque_motor_beyond_the_guard(hot_bags):
    """VMSC (ev_controllers.dtc, step 2), checked on the recorded law state at the end of
    every tick: whenever the two torque estimates differ by more than the guard and the
    master may change (it has held for the dwell, or has just changed), the master is the
    motor with the lower |T|. Exact: the rule runs on these very estimates."""
    d = load_run(hot_bags['vmsc'])
    ctl = d.metadata['rig.inverter_controller']['dtc']
    guard = ctl['master_guard_n_m']
    dwell = round(ctl['master_dwell_s'] / d.metadata['rig.plant']['sim']['ts_s'])
    law = d.law_state['left']
    t_f, t_r = np.abs(law['torque_n_m_front']), np.abs(law['torque_n_m_rear'])
    # the recorded dwell is after the rule: it was incremented unless the master changed, so
    # the rule could act in this period when the recorded dwell is > the dwell or 0 (changed)
    free = (law['master_dwell_periods'] > dwell) | (law['master_dwell_periods'] == 0)
    decided = (np.abs(t_f - t_r) > guard) & free
    lower = np.where(t_r < t_f, 1.0, 0.0)
    assert decided.sum() > 100
    np.testing.assert_array_equal(law['master'][decided], lower[decided])
    # the hot motor really makes the master change on its side, and only there
    assert law['master_changes'][-1] > 10
    assert d.law_state['right']['master_changes'][-1] == 0


def test_each_strategy_pins_what_it_says(hot_bags):
    """fixed_front / fixed_rear: that motor is the master at every tick; mean: neither
    (NO_MASTER) and no master change; the paper-faithful default stays VMSC."""
    want = {'fixed_front': 0.0, 'fixed_rear': 1.0, 'mean': NO_MASTER}
    for strategy, master in want.items():
        d = load_run(hot_bags[strategy])
        for side in ('left', 'right'):
            law = d.law_state[side]
            assert np.all(law['master'] == master), (strategy, side)
            assert law['master_changes'][-1] == 0
    assert resolve(Scenario()).controller.dtc.master_strategy == 'vmsc'


def test_scenario_files_resolve_to_what_they_say():
    a = resolve(load_scenario('hot_rl_motor'))
    assert a.plant.motors[2].r_r_ohm == pytest.approx(1.3 * a.plant.motors[0].r_r_ohm)
    assert a.plant.sim.mechanics == 'motor_only' and a.profile.name == 'paper_route'
    b = resolve(load_scenario('ice_patch_fl'))
    assert b.plant.sim.mechanics == 'vehicle' and len(b.profile.patches) == 1
    c = resolve(load_scenario('mu_split_start'))
    assert c.duration_s == 10.0 and c.profile.setpoint(0.0).surface_indices == (4, 1, 4, 1)
    d = resolve(load_scenario('worn_tyre_rr'))
    assert d.plant.wheel_radii_m == (0.32, 0.32, 0.32, 0.3136)


def test_scenario_file_errors_are_named(tmp_path):
    from ev_common.config import ConfigError
    with pytest.raises(ConfigError, match="unknown scenario 'hot_rl'.*hot_rl_motor"):
        load_scenario('hot_rl')
    bad = tmp_path / 's.yaml'
    bad.write_text('route: paper_route\nmaster_stratgy: mean\n')
    with pytest.raises(ConfigError, match=r's\.yaml: unknown parameter master_stratgy'):
        load_scenario(bad)
    bad.write_text('route: paper_route\nplant_overlays: [missing.plant.yaml]\n')
    with pytest.raises(ConfigError, match='plant_overlays: file not found'):
        load_scenario(bad)
    bad.write_text('route: paper_route\nmaster_strategy: biggest\n')
    with pytest.raises(ConfigError, match="unknown master strategy 'biggest'"):
        resolve(load_scenario(bad))


def test_run_takes_a_scenario_file(tmp_path, capsys):
    from ev_rig.compose.run import main
    assert main(['--scenario', 'hot_rl_motor', '--master-strategy', 'mean', '--duration',
                 '0.05', '--out', str(tmp_path), '--quiet']) == 0
    bag = tmp_path / 'hot_rl_motor_dtc_pi_mean.mcap'
    d = load_run(bag)
    assert d.metadata['rig.scenario']['name'] == 'hot_rl_motor'
    assert d.metadata['rig.inverter_controller']['dtc']['master_strategy'] == 'mean'
    assert d.metadata['rig.plant']['wheels']['rl']['motor']['r_r_ohm'] == 0.28665
    assert main(['--scenario', 'nope', '--quiet']) == 2
    assert 'unknown scenario' in capsys.readouterr().err


def test_torque_conflicts_arise_only_with_different_motors(tmp_path):
    """The comparison's conflict share (periods in which one inverter's two motors' torque
    states differ): nil with four equal motors (one speed loop per inverter gives both motors
    the same reference, and equal motors on one vector make bit-identical torques), and
    present with the hot rl motor, on the left inverter only; the share is the laws' own count
    over the periods run."""
    from ev_rig.studies.compare import conflict_share
    runs = {}
    for name, plant in (('equal', None), ('hot', HOT_RL)):
        r = resolve(Scenario(mechanics='motor_only', duration_s=1.0, plant_params_file=plant))
        runs[name] = load_run(run(r, tmp_path / f'{name}.mcap', progress=False).bag_path)
    assert conflict_share(runs['equal']) == 0.0
    hot = conflict_share(runs['hot'])
    d = runs['hot']
    t_f, t_r = d.sample('torque_n_m_fr'), d.sample('torque_n_m_rr')
    np.testing.assert_array_equal(t_f, t_r)         # the right inverter's motors are equal
    assert d.law_state['right']['torque_conflicts'][-1] == 0.0
    left = d.law_state['left']['torque_conflicts']
    assert np.all(np.diff(left) >= 0) and np.all(np.diff(left) <= 20)   # <= 20 periods a tick
    assert hot == left[-1] / 2 / (1000 * 20) > 0.001, hot    # 1 s: 1000 ticks of 20 periods


def test_breakdown_slip_is_the_torque_maximum_of_constant_stator_flux(params):
    """The study's pull-out threshold R_r / (sigma L_r) and its flux criterion's breakdown
    torque 3/4 p (1 - sigma) psi_s^2 / (sigma L_s) against a numerical maximisation of the
    constant-stator-flux torque of the T-circuit, T(w_sl) from the steady-state equations with
    |psi_s| held (solve for the currents at a unit flux): the slip at the maximum agrees to the
    grid's resolution (0.01 %), the torque there to 1e-8 (the curve is flat at its top, so
    the grid's error enters squared)."""
    from ev_rig.studies.vmsc import breakdown_slip_frequency, breakdown_torque_n_m
    m = params.motor

    def torque(w_sl):
        # synchronous frame, stator flux 1 Wb along d: psi_r from the rotor equation
        # 0 = R_r i_r + j w_sl psi_r with i_r = (psi_r - L_m/L_s psi_s) / (sigma L_r)
        k = m.l_m_h / m.l_s_h
        psi_r = k / (1 + 1j * w_sl * m.sigma * m.l_r_h / m.r_r_ohm)
        i_r = (psi_r - k) / (m.sigma * m.l_r_h)
        i_s = (1.0 - m.l_m_h * i_r) / m.l_s_h
        return 1.5 * m.pole_pairs * np.imag(np.conj(1.0) * i_s)
    grid = np.linspace(1.0, 500.0, 200001)
    values = [torque(w) for w in grid]
    best = grid[np.argmax(values)]
    expected = breakdown_slip_frequency(m.r_r_ohm, m.l_r_h, m.sigma)
    assert best == pytest.approx(expected, rel=1e-4)
    assert max(values) == pytest.approx(
        breakdown_torque_n_m(1.0, m.pole_pairs, m.l_s_h, m.sigma), rel=1e-8)


def test_the_study_writes_one_record_per_run(tmp_path, capsys):
    """python -m ev_rig.vmsc on scenario a with two strategies: one record per run in
    vmsc.json with the issue's fields, the master changes as the law counted them, and the
    table. (The hot motor's slip stays well short of breakdown on the paper route: no
    pull-out.)"""
    import dataclasses
    import json

    from ev_rig.analysis.metrics import analyze
    from ev_rig.studies.vmsc import main, run_figures
    assert main(['--scenarios', 'a', '--master-strategy', 'vmsc,mean', '--out', str(tmp_path),
                 '--no-plots', '--workers', '1']) == 0
    records = json.loads((tmp_path / 'vmsc.json').read_text())
    assert [(r['scenario'], r['strategy']) for r in records] == [
        ('hot_rl_motor', 'vmsc'), ('hot_rl_motor', 'mean')]
    for r in records:
        assert set(r) >= {'scenario', 'strategy', 'master_changes', 'wheels', 'energy_net_wh'}
        d = load_run(r['bag'])
        assert r['master_changes']['left'] == d.law_state['left']['master_changes'][-1]
        # the worker's figures are those of the kept bag analysed again here
        again = dataclasses.asdict(run_figures(*analyze(r['bag'])))
        assert json.dumps(again, sort_keys=True, default=float) == json.dumps(r, sort_keys=True)
        assert not any(w['pulled_out'] or w['flux_collapsed'] for w in r['wheels'])
    assert records[0]['master_changes']['left'] > 100 and records[1]['master_changes'] == {
        'left': 0, 'right': 0}
    assert '| hot_rl_motor | mean |' in (tmp_path / 'table.md').read_text()
    assert main(['--scenarios', 'z']) == 2
    assert "unknown scenario(s) ['z']" in capsys.readouterr().err

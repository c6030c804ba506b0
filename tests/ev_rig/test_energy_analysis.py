"""The energy and speed-tolerance analysis (ev_rig.analysis.energy) against second methods."""
import numpy as np
import pytest

from ev_driver.profiles import load_profile
from ev_rig.analysis.energy import (
    EnergyBreakdown,
    energy_between,
    excursions,
    gtr15_band,
    road_load_work,
)


@pytest.fixture(scope='module')
def wltc():
    return load_profile('wltc_class3b')


def test_gtr15_band_equals_brute_force_extremes(wltc):
    """Second method: the trace sampled every 1 ms over [t - 1, t + 1], min and max taken.
    The trace is linear between samples, so the dense extremes are exact up to the 1 ms grid
    (at most 1 ms x the steepest slope, 1.67 m/s2: 2e-3 m/s) and never beyond the exact ones."""
    t = np.random.default_rng(5).uniform(0.0, 1800.0, 400)
    lo, hi = gtr15_band(wltc.time_s, wltc.speed_m_per_s, t)
    tol = 2.0 / 3.6
    for ti, a, b in zip(t, lo, hi):
        grid = np.linspace(ti - 1.0, ti + 1.0, 2001)
        v = np.interp(grid, wltc.time_s, wltc.speed_m_per_s)
        assert a + tol <= v.min() + 1e-12 and v.min() - (a + tol) < 2e-3
        assert b - tol >= v.max() - 1e-12 and (b - tol) - v.max() < 2e-3


def test_excursions_name_start_end_and_size():
    t = np.arange(10) * 0.1
    beyond = np.array([0, 0, 0.1, 0.3, 0, 0, 0, 0.2, 0, 0])
    got = excursions(t, beyond, 0.1)
    assert np.allclose(got, [(0.2, 0.4, 0.3 * 3.6), (0.7, 0.8, 0.2 * 3.6)], rtol=0, atol=1e-12)


def test_road_load_work_equals_quadrature(wltc):
    """Closed form per linear segment against the midpoint rule on a 1 ms grid of the same
    piecewise-linear trace: the cells never straddle a 1 s sample, so the inertial part is exact
    and the rolling and aero parts are O(dt^2) (~1e-8 relative)."""
    veh = {'mass_kg': 1540.0, 'air_density_kg_per_m3': 1.2, 'frontal_area_m2': 2.6,
           'drag_coefficient': 0.3, 'rolling_resistance_coefficient': 0.01}
    net, positive, dist = road_load_work(wltc.time_s, wltc.speed_m_per_s, veh, 0.0, 600.0)
    dt = 1e-3
    t = (np.arange(600_000) + 0.5) * dt
    v = np.interp(t, wltc.time_s, wltc.speed_m_per_s)
    a = np.diff(wltc.speed_m_per_s)[np.floor(t).astype(int)]   # constant on each 1 s segment
    power = (veh['mass_kg'] * a + 0.01 * 1540.0 * 9.81 + 0.5 * 1.2 * 2.6 * 0.3 * v ** 2) * v
    assert net == pytest.approx(np.sum(power) * dt, rel=1e-6)
    assert dist == pytest.approx(np.sum(v) * dt, rel=1e-9)
    assert positive > net > 0.0


def test_wltc_class3b_phase_distances_are_the_published_ones(wltc):
    """Phase boundaries of data/phases.yaml against the published distances (GTR 15 tables,
    SOURCE.md: 3095 / 4756 / 7162 / 8254 m, rounded to 1 m)."""
    veh = {'mass_kg': 1.0, 'air_density_kg_per_m3': 0.0, 'frontal_area_m2': 0.0,
           'drag_coefficient': 0.0, 'rolling_resistance_coefficient': 0.0}
    published = {'Low': 3095, 'Medium': 4756, 'High': 7162, 'Extra High': 8254}
    phases = wltc.phase_bounds()
    assert [p[0] for p in phases] == list(published)
    for name, a, b in phases:
        assert road_load_work(wltc.time_s, wltc.speed_m_per_s, veh, a, b)[2] == \
            pytest.approx(published[name], abs=0.5)


def test_energy_between_closes_a_constructed_balance():
    """A state record built to balance: the residual is zero, tractive and stored energy are
    the documented sums, and the phase picks the samples at its bounds."""
    t = np.array([0.0, 1.0, 2.0])
    z = np.zeros(3)
    st = {'distance_m': np.array([0, 10, 30.0]), 'soc': np.array([0.9, 0.89, 0.88]),
          'terminal_energy_out_j': np.array([0, 100, 300.0]),
          'terminal_energy_in_j': np.array([0, 0, 20.0]),
          'battery_loss_j': np.array([0, 1, 3.0]), 'copper_loss_j': np.array([0, 20, 50.0]),
          'friction_loss_j': np.array([0, 1, 2.0]), 'tyre_loss_j': np.array([0, 1, 2.0]),
          'brake_loss_j': np.array([0, 0, 10.0]), 'road_work_j': np.array([0, 30, 90.0]),
          'grade_work_j': z, 'external_work_j': z,
          'body_kinetic_energy_j': np.array([0, 40, 100.0]),
          'kinetic_energy_j': np.array([0, 45, 110.0]),
          'magnetic_energy_j': np.array([0, 2, 2.0]), 'dc_link_energy_j': np.array([5, 5, 6.0])}
    st['chemical_energy_j'] = (st['battery_loss_j'] + st['copper_loss_j'] + st['friction_loss_j']
                               + st['tyre_loss_j'] + st['brake_loss_j'] + st['road_work_j']
                               + st['kinetic_energy_j'] + st['magnetic_energy_j']
                               + st['dc_link_energy_j'] - 5.0)
    e = energy_between(st, t, 'p', 0.9, 2.0)
    assert isinstance(e, EnergyBreakdown) and (e.t_start_s, e.t_end_s) == (1.0, 2.0)
    assert e.residual_j == pytest.approx(0.0, abs=1e-12)
    assert e.tractive_j == pytest.approx(60.0 + 60.0)
    assert e.delta_stored_j == pytest.approx(5.0 + 0.0 + 1.0)
    assert e.net_kwh_per_100km == pytest.approx(180.0 / 3.6e6 / (20.0 / 1e5))



def test_copper_loss_split_is_the_steady_state_circuits():
    """A machine in sinusoidal steady state, solved as phasors of the T circuit in the
    rotor-flux frame (rotor flux Psi real: I_r = -j w_sl Psi / R_r, I_s = (Psi - L_r I_r) /
    L_m), sampled in the stationary frame every Ts: the split's magnetising part is
    1.5 R_s (Psi / L_m)^2 and its torque part 1.5 (R_s i_q^2 + R_r i_rq^2) with
    i_q = w_sl L_r Psi / (R_r L_m) and i_rq = -w_sl Psi / R_r, over the periods sampled
    (1e-9 relative: only the frame's rotation rounds)."""
    from ev_plant.params import load_plant_params
    from ev_rig.analysis.energy import copper_loss_split_j
    m = load_plant_params().motor
    motor = {k: getattr(m, k) for k in ('r_s_ohm', 'r_r_ohm', 'l_s_h', 'l_r_h', 'l_m_h')}
    psi, w_sl, w_e, ts = 0.9, 4.0, 150.0, 5e-5
    i_r = -1j * w_sl * psi / m.r_r_ohm
    i_s = (psi - m.l_r_h * i_r) / m.l_m_h
    psi_s = m.l_s_h * i_s + m.l_m_h * i_r
    t = np.arange(2001) * ts
    rot = np.exp(1j * (w_e * t + 0.3))
    mag, torque = copper_loss_split_j(t, (i_s * rot).real, (i_s * rot).imag,
                                      (psi_s * rot).real, (psi_s * rot).imag, motor, ts)
    span = 2000 * ts
    assert mag == pytest.approx(1.5 * m.r_s_ohm * (psi / m.l_m_h) ** 2 * span, rel=1e-9)
    i_q = w_sl * m.l_r_h * psi / (m.r_r_ohm * m.l_m_h)
    assert torque == pytest.approx(1.5 * (m.r_s_ohm * i_q ** 2 + m.r_r_ohm * abs(i_r) ** 2)
                                   * span, rel=1e-9)


def test_copper_loss_split_sums_to_the_plants_metered_copper_loss(tmp_path):
    """On a recorded run (the paper route's first second, every switching period kept), the
    two parts over the four motors sum to the copper loss the plant integrates (its RK4 state)
    within 0.2 %: the currents are linear within a period, so the period mean squares from the
    sampled ends are exact but for the last period and the frame's turn within a period."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    r = resolve(Scenario(duration_s=1.0, recording='full'))
    m, d = analyze(run(r, tmp_path / 'run.mcap', progress=False).bag_path)
    split = sum(mm.copper_loss_magnetising_j + mm.copper_loss_torque_j for mm in m.motors)
    assert split == pytest.approx(d.state['copper_loss_j'][-1], rel=2e-3)
    assert all(mm.copper_loss_torque_j > 0 and mm.copper_loss_magnetising_j > 0
               for mm in m.motors)

"""Iron loss (ev_plant.motor.iron_loss_power, in the kernel) and the loss-minimising flux
strategy against the equivalent circuit: a hand computation at a steady operating point, the
energy balance with every loss term, and the strategy's saving at light load."""
import math
import os

import numpy as np
import pytest

from ev_common.config import config_dir
from ev_controllers.params import load_inverter_controller_params
from ev_plant.laws import vector_sequence
from ev_plant.layout import E_FE, PSI, TH_FE
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput

CONFIG = config_dir()
IRON = os.pathsep.join(str(CONFIG / f) for f in ('plant.yaml', 'iron_loss.plant.yaml'))
ALL_LOSSES = os.pathsep.join((IRON, str(CONFIG / 'inverter_losses.plant.yaml')))
LOSS_MIN = os.pathsep.join(str(CONFIG / f) for f in ('controllers.yaml',
                                                     'controllers_loss_min_flux.yaml'))


@pytest.fixture(scope='module')
def iron():
    return load_plant_params(IRON)


@pytest.mark.parametrize('psi_s,theta,f_hz', [(0.95, 0.3, 50.0), (0.5, -3.0, 12.0),
                                              (0.7, 3.1, -30.0)])
def test_iron_loss_of_a_tick_equals_the_hand_computation(iron, psi_s, theta, f_hz):
    """Every motor's stator flux at angle theta, having turned by 2 pi f tc over the last tick
    (TH_FE: the angle at that tick's start, across the +/-pi cut for the third case): the
    tick's iron loss is (k_h |f| + k_e f^2) |psi_s|^2 per motor, by hand. The power is held
    over the tick, so RK4 integrates it exactly (1e-9 relative, over one period)."""
    plant = Plant(iron)
    mp = iron.motor
    tc = iron.sim.tc_s
    for m in range(4):
        plant.state[PSI + 4 * m:PSI + 4 * m + 4] = (psi_s * math.cos(theta),
                                                    psi_s * math.sin(theta), 0.0, 0.0)
        plant.state[TH_FE + m] = theta - 2 * math.pi * f_hz * tc
    e0 = plant.state[E_FE]
    plant.advance_periods(vector_sequence([0]), vector_sequence([0]),
                          RoadInput.flat(iron.tyre), 1)
    hand = 4 * (mp.iron_hysteresis_w_per_hz_wb2 * abs(f_hz)
                + mp.iron_eddy_w_per_hz2_wb2 * f_hz ** 2) * psi_s ** 2
    assert plant.state[E_FE] - e0 == pytest.approx(hand * iron.sim.ts_s, rel=1e-9)
    assert plant.state[TH_FE] == pytest.approx(theta, abs=1e-12)


def test_rated_point_share():
    """The overlay's coefficients give 300 W at 50 Hz and 1 Wb: 2.0 % of the 15 kW rating
    (iron_loss.plant.yaml's sizing)."""
    m = load_plant_params(IRON).motor
    assert m.iron_loss_w(50.0, 1.0) == pytest.approx(300.0, rel=1e-12)
    assert load_plant_params().motor.iron_loss_w(50.0, 1.0) == 0.0


def _run(tmp_path, name, **fields):
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    r = resolve(Scenario(**fields))
    return analyze(run(r, tmp_path / f'{name}.mcap', progress=False).bag_path)


@pytest.mark.parametrize('route,mechanics,duration_s,flux', [
    ('paper_route', 'motor_only', 4.5, 'rated'),
    ('paper_route', 'motor_only', 4.5, 'loss_minimising'),
    ('wltc_class3b', 'vehicle', 16.0, 'loss_minimising')])
def test_energy_balance_closes_with_every_loss(tmp_path, route, mechanics, duration_s, flux):
    """With iron and inverter losses: DTC + PI on the paper route to 4.5 s (start, straight,
    the regenerative step at 4 s) with either flux strategy, and the first 16 s of WLTC 3b in
    vehicle mode (standstill, parking and pre-magnetisation, the first start): cells = every
    loss + work + stored energy within 0.5 % of the cells' energy (the issue's bound; observed
    7e-5 in all three), and each loss term is there."""
    from ev_controllers.params import default_controllers_files
    controllers = None if flux == 'rated' else os.pathsep.join(
        (default_controllers_files(mechanics), str(CONFIG / 'controllers_loss_min_flux.yaml')))
    m, _d = _run(tmp_path, flux, route=route, mechanics=mechanics, duration_s=duration_s,
                 plant_params_file=ALL_LOSSES, recording='ticks', controllers_file=controllers)
    e = m.energy
    assert m.flux_strategy == flux
    # each term is there (at the WLTC's crawl the iron loss is small: f ~ 1 Hz)
    share = 0.01 if route == 'paper_route' else 1e-3
    for term in (e.iron_loss_j, e.inverter_conduction_loss_j, e.inverter_switching_loss_j):
        assert term > share * e.copper_loss_j
    if route == 'paper_route':
        assert e.returned_j > 0.0
    assert abs(e.residual_j) <= 0.005 * e.chemical_j, e.residual_j / e.chemical_j


def circuit_losses(mp, torque, psi_s, omega_m):
    """Copper and iron loss (W) of one motor in steady state at torque T, stator flux |psi_s|
    and speed omega_m, from the rotor-flux frame: |psi_s|^2 = (L_s / L_m)^2 psi_r^2 +
    (sigma L_s i_q)^2 with i_q = T L_r / (1.5 p L_m psi_r), solved for psi_r^2 (the larger
    root: the stable branch below breakdown)."""
    a = (mp.l_s_h / mp.l_m_h) ** 2
    b = (mp.sigma * mp.l_s_h * torque * mp.l_r_h / (1.5 * mp.pole_pairs * mp.l_m_h)) ** 2
    psi_r = math.sqrt((psi_s ** 2 + math.sqrt(psi_s ** 4 - 4 * a * b)) / (2 * a))
    i_d = psi_r / mp.l_m_h
    i_q = torque * mp.l_r_h / (1.5 * mp.pole_pairs * mp.l_m_h * psi_r)
    i_r = mp.l_m_h / mp.l_r_h * i_q
    p_cu = 1.5 * (mp.r_s_ohm * (i_d ** 2 + i_q ** 2) + mp.r_r_ohm * i_r ** 2)
    f = (mp.pole_pairs * omega_m + mp.r_r_ohm * mp.l_m_h * i_q / (mp.l_r_h * psi_r)) \
        / (2 * math.pi)
    return p_cu, mp.iron_loss_w(f, psi_s)


STEADY_ROUTE = """name: steady_50
description: 0 -> 50 km/h in 0.5 s, then held (a light, steady load in motor_only mode)
phases:
  - {name: ramp, t_end_s: 0.5, speed_km_per_h: 50.0, speed_ramp_s: 0.5,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: hold, t_end_s: 3.0, speed_km_per_h: 50.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
"""


def test_loss_minimising_flux_saves_at_light_load_as_the_circuit_predicts(tmp_path, iron):
    """motor_only at a held 50 km/h (each motor carries a quarter of the road load, ~20 N m,
    a fifth of rated torque), rated flux against the loss-minimising strategy, means over
    2-3 s of the bag, per motor, against the closed form of the circuit at the measured
    torque, speed and mean |psi_s|:

    - iron loss within 2 %: the same formula, but the plant's frequency is the flux angle's
      change over each tick, which carries the flux ripple's angle jitter (it adds to the mean
      of f^2): observed +0.2 % (rated) and +1.1 % (loss-minimising, a lower flux at which the
      same flux band is a larger angle);
    - copper loss at least the closed form's and at most 40 % above it: the closed form has
      sinusoidal currents, and the current ripple of the hysteresis controller (torque
      ripple ~16 N m rms at Ts = 50 us) adds copper loss, observed +24 % (rated) and +34 %;
    - with the strategy, pre-magnetisation builds the flux before the torque is asked;
    - the strategy saves at least 70 % of the copper + iron saving the closed form predicts
      between the two fluxes at the same torque and speed (observed 89 %: the ripple's
      copper loss is about the same at both fluxes)."""
    route = tmp_path / 'steady.yaml'
    route.write_text(STEADY_ROUTE)
    got = {}
    for flux in ('rated', 'loss_minimising'):
        _m, d = _run(tmp_path, flux, route=str(route), mechanics='motor_only',
                     plant_params_file=IRON, recording='full',
                     controllers_file=LOSS_MIN if flux != 'rated' else None)
        st, t = d.state, d.t_plant
        i0, i1 = (int(np.argmin(np.abs(t - x))) for x in (2.0, 3.0))
        span = t[i1] - t[i0]
        p_cu = (st['copper_loss_j'][i1] - st['copper_loss_j'][i0]) / span / 4
        p_fe = (st['iron_loss_j'][i1] - st['iron_loss_j'][i0]) / span / 4
        ticks = slice(i0, i1)
        torque = float(np.mean(d.wheel_torque[ticks]))
        omega_m = float(np.mean(d.wheel_speed[ticks])) * iron.vehicle.gear_ratio
        rows = (d.sample('t_s') >= 2.0) & (d.sample('t_s') < 3.0)
        psi = float(np.mean([d.sample(f'psi_s_wb_{w}')[rows] for w in ('fl', 'fr', 'rl',
                                                                        'rr')]))
        cu, fe = circuit_losses(iron.motor, torque, psi, omega_m)
        assert p_fe == pytest.approx(fe, rel=0.02), (flux, p_fe, fe)
        assert cu <= p_cu <= 1.4 * cu, (flux, p_cu, cu)
        got[flux] = (p_cu + p_fe, torque, omega_m, psi)
        if flux != 'rated':
            # pre-magnetisation built the flux before the speed loop asked for torque: at
            # least 90 % of the floor over its last 10 ms (observed 96-104 %)
            pre = (d.sample('t_s') >= 0.02) & (d.sample('t_s') < 0.03)
            floor = load_inverter_controller_params(LOSS_MIN).flux.minimum_flux_wb
            assert np.min(d.sample('psi_s_wb_fl')[pre]) >= 0.9 * floor
    rated, low = got['rated'], got['loss_minimising']
    assert low[3] < 0.8 * rated[3]               # the strategy did lower the flux
    predicted = sum(circuit_losses(iron.motor, rated[1], rated[3], rated[2])) \
        - sum(circuit_losses(iron.motor, rated[1], low[3], rated[2]))
    assert predicted > 0.0
    assert rated[0] - low[0] >= 0.7 * predicted, (rated, low, predicted)

"""The inverters' junction temperatures (ev_plant.power_thermal) against the Foster network's
closed form, the device booking against the conduction rule, and the energy balance with the
drops following the junctions."""
import math
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_plant import laws
from ev_plant.devices import drop_curve, energy_curve, load_part
from ev_plant.layout import E_DEV, N_DEVICES, TH_HS, TH_J, TH_LEG_DIODE, TH_LEG_IGBT, V_C
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from ev_plant.power_thermal import power_thermal_tick
from tests.conftest import replace

FILES = ('plant.yaml', 'inverter_losses.plant.yaml', 'junction_temperature.plant.yaml')


@pytest.fixture(scope='module')
def coupled():
    return load_plant_params(os.pathsep.join(str(config_dir() / f) for f in FILES))


@pytest.mark.parametrize('t_s', [1e-3, 1e-2, 0.1, 1.0, 30.0])
def test_a_loss_step_into_one_igbt_follows_the_foster_networks_closed_form(coupled, t_s):
    """A constant 300 W into the left inverter's upper IGBT of leg a from rest: its junction
    is T_hs(t) + R_cs P + sum_k r_k P (1 - e^(-t / tau_k)), the heatsink T_cool + R_hs P (1 -
    e^(-t / (R_hs C_hs))), the leg's other devices at the case's T_hs + R_cs P, the right
    inverter at the coolant's. Exact to 1e-9 K: the tick's zero-order hold is the exact
    solution for a loss constant over the tick."""
    p = coupled
    plant = Plant(p)
    x = plant.state.copy()
    vp = plant.arrays(RoadInput.flat(p.tyre)).vehicle
    tc = p.sim.tc_s
    power = 300.0
    n = int(round(t_s / tc))
    for _ in range(n):
        x[E_DEV] += power * tc
        power_thermal_tick(x, vp, tc)
    part = load_part(p.inverter.part)
    th = p.inverter_thermal
    t_cool = th.coolant_temperature_degc
    r_hs, c_hs = th.heatsink_to_coolant_k_per_w, th.heatsink_capacitance_j_per_k
    t = n * tc
    t_hs = t_cool + r_hs * power * (1.0 - math.exp(-t / (r_hs * c_hs)))
    t_case = t_hs + part.r_th_cs_k_per_w * power
    t_j = t_case + sum(r * power * (1.0 - math.exp(-t / tau)) for r, tau in part.igbt_foster)
    assert x[TH_HS] == pytest.approx(t_hs, abs=1e-9)
    assert x[TH_J] == pytest.approx(t_j, abs=1e-9)
    np.testing.assert_allclose(x[TH_J + 1:TH_J + 4], t_case, atol=1e-9)
    np.testing.assert_allclose(x[TH_J + 12:TH_J + N_DEVICES], t_cool, atol=1e-12)
    assert x[TH_HS + 1] == t_cool
    assert x[TH_LEG_IGBT] == x[TH_J] and x[TH_LEG_DIODE] == pytest.approx(t_case, abs=1e-9)


def test_the_losses_are_booked_to_the_device_that_carries_the_current(coupled):
    """One period of the left inverter in V1 = (1, 0, 0) after V0 with leg currents a > 0, b,
    c < 0: leg a rises against a current out of it, so its upper IGBT turns on (E_on) and its
    lower diode recovers (E_rr), and the upper IGBT conducts; legs b and c stay low with the
    current into them: their lower IGBTs conduct. Nothing else is booked; the amounts are the
    part's curves at the junctions' 65 C within 0.5 % (the kernel's grid)."""
    p = coupled
    plant = Plant(p)
    fl, rl = (30.0, -20.0), (25.0, 10.0)
    for m, (ia, ib) in ((0, fl), (2, rl)):
        mp = p.motors[m]
        plant.state[4 * m:4 * m + 4] = (mp.l_s_h * ia, mp.l_s_h * ib, mp.l_m_h * ia,
                                        mp.l_m_h * ib)
    e0 = plant.state[E_DEV:E_DEV + N_DEVICES].copy()
    v_dc = float(plant.state[V_C])
    plant.advance_periods(laws.vector_sequence([1]), laws.vector_sequence([0]),
                          RoadInput.flat(p.tyre), 1)
    booked = plant.state[E_DEV:E_DEV + N_DEVICES] - e0
    # legs a, b, c: devices 0-3, 4-7, 8-11 (upper IGBT, lower IGBT, upper diode, lower diode)
    nonzero = set(np.flatnonzero(booked > 0.0))
    assert nonzero == {0, 3, 5, 9}, booked
    # the amounts: E_on(55 A) plus the period's conduction, and E_rr(55 A), at the bus's V_dc
    part = load_part(p.inverter.part)
    scale = v_dc / part.e_on.v_test_v
    a = np.array([55.0])
    assert booked[0] == pytest.approx(
        float(energy_curve(part.e_on, a)[0]) * scale
        + float(drop_curve(part.igbt_channel, 65.0, a)[0]) * 55.0 * p.sim.ts_s, rel=5e-3)
    assert booked[3] == pytest.approx(float(energy_curve(part.e_rr, a)[0]) * scale, rel=5e-3)


def test_the_energy_balance_closes_with_the_drops_following_the_junctions(coupled):
    """A V/f start with the lossy, thermally coupled inverters: the junctions warm (the drops
    change with them) and the battery still equals the losses plus the stored energy within
    1e-5 of the terminal energy (RK4's error on this start: ~2e-6)."""
    plant = Plant(coupled)
    x0 = plant.state.copy()
    up = laws.vf_sigma_delta(0.0, 20.0, 0.3, laws.RATED_VOLTS_PER_HZ, 10.0, coupled.sim.ts_s)
    plant.advance(up, up.copy(), RoadInput.flat(coupled.tyre), n_ticks=400)
    led = plant.energy_ledger(since=x0)
    assert plant.state[TH_J] > coupled.inverter_thermal.coolant_temperature_degc + 1.0
    assert abs(led.residual_j / led.terminal_out_j) < 1e-5


def test_coupling_without_a_part_is_a_named_error(params):
    with pytest.raises(ConfigError, match='inverter_thermal.coupled.*datasheet part'):
        replace(params, inverter_thermal={'coupled': True})


def test_the_analysis_reports_each_legs_junctions(coupled, tmp_path):
    """A coupled run's analysis: six legs with their IGBT and diode peaks above the coolant
    (the start's magnetising current heats them), no hotter than the bag's own junction
    channels say, the heatsink between, and the junction plot."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.analysis.plots import write_plots
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    plant = os.pathsep.join(str(config_dir() / f) for f in FILES)
    r = resolve(Scenario(mechanics='motor_only', duration_s=0.2, plant_params_file=plant))
    m, d = analyze(run(r, tmp_path / 'j.mcap', progress=False).bag_path)
    assert [(j.side, j.leg) for j in m.junctions] == [(s, leg) for s in ('left', 'right')
                                                      for leg in 'abc']
    t_cool = coupled.inverter_thermal.coolant_temperature_degc
    for j in m.junctions:
        bag = d.state[f'igbt_junction_temperature_degc_{j.side}_{j.leg}']
        assert j.igbt_peak_degc == float(np.max(bag[1:]))
        assert j.igbt_peak_degc > j.heatsink_peak_degc > t_cool
        assert j.diode_peak_degc > t_cool
    files = write_plots(m, d, tmp_path / 'j')
    assert tmp_path / 'j_junction_temperatures.png' in files

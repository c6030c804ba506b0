"""Inverter conduction and switching losses (ev_plant.inverter, in the kernel): against a
hand computation of the datasheet formulas at fixed operating points, zero current, and the
energy balance with every loss term."""
import math
import os

import numpy as np
import pytest

from ev_common.config import config_dir
from ev_plant import kernel
from ev_plant.layout import E_INV_COND, E_INV_SW, N_STATE, PSI, V_C
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from tests.conftest import HAND_INVERTER, replace

LOSSY = os.pathsep.join(str(config_dir() / f) for f in ('plant.yaml',
                                                        'inverter_losses.plant.yaml'))


@pytest.fixture(scope='module')
def lossy(params):
    """The plant with the hand-valued inverter model (the part's curves: test_devices)."""
    return replace(params, inverter=HAND_INVERTER)


def with_stator_currents(plant, currents):
    """The plant state with the given stator currents (alpha, beta per motor, fl fr rl rr)
    and no rotor current: psi_s = L_s i_s, psi_r = L_m i_s."""
    x = plant.state.copy()
    for m, (ia, ib) in enumerate(currents):
        mp = plant.params.motors[m]
        x[PSI + 4 * m:PSI + 4 * m + 4] = (mp.l_s_h * ia, mp.l_s_h * ib, mp.l_m_h * ia,
                                          mp.l_m_h * ib)
    return x


def hand_conduction(inv, sw, i_alpha, i_beta):
    """sum over a leg set of (V0 + r |i|) |i|, the device chosen by hand from the switch state
    and the current's direction; and the leg pole voltages' alpha-beta drop."""
    ia = i_alpha
    ib = -0.5 * i_alpha + math.sqrt(3) / 2 * i_beta
    ic = -0.5 * i_alpha - math.sqrt(3) / 2 * i_beta
    loss, drop = 0.0, []
    for s, i in zip(sw, (ia, ib, ic)):
        igbt = (s == 1 and i > 0) or (s == 0 and i < 0)
        v = (inv.igbt_threshold_v + inv.igbt_slope_ohm * abs(i)) if igbt else \
            (inv.diode_threshold_v + inv.diode_slope_ohm * abs(i))
        loss += v * abs(i)
        drop.append(-math.copysign(v, i))
    dva = (2 * drop[0] - drop[1] - drop[2]) / 3
    dvb = (drop[1] - drop[2]) / math.sqrt(3)
    return loss, dva, dvb


@pytest.mark.parametrize('sw', [(1, 0, 0), (1, 1, 0), (0, 1, 1), (1, 1, 1), (0, 0, 0)])
def test_conduction_loss_and_drop_equal_the_hand_computation(lossy, sw):
    """Left inverter feeding fl (30, -20 A) and rl (25, 10 A) alpha-beta: the kernel's
    conduction loss and the voltage its motors see equal the datasheet formula evaluated by
    hand (to 1e-9 relative: the same arithmetic in another order)."""
    plant = Plant(lossy)
    x = with_stator_currents(plant, [(30.0, -20.0), (0.0, 0.0), (25.0, 10.0), (0.0, 0.0)])
    sw6 = np.array([*sw, 0, 0, 0], dtype=np.int64)
    road = RoadInput.flat(lossy.tyre).packed
    dx, dx_ideal = np.zeros(N_STATE), np.zeros(N_STATE)
    wk = np.zeros(kernel.N_WORK)
    kernel.hold_device_drops(x, sw6, plant._mp, plant._vp, wk)   # a period's start
    kernel.derivative(x, sw6, plant._mp, plant._vp, plant._soc_bp, plant._ocv, road, 0, dx, wk)
    ideal = Plant(load_plant_params())
    kernel.derivative(x, sw6, ideal._mp, ideal._vp, ideal._soc_bp, ideal._ocv, road, 0,
                      dx_ideal, wk)
    loss, dva, dvb = hand_conduction(lossy.inverter, sw, 55.0, -10.0)
    assert dx[E_INV_COND] == pytest.approx(loss, rel=1e-9)
    for m in (0, 2):            # both left motors see the same drop
        assert dx[PSI + 4 * m] - dx_ideal[PSI + 4 * m] == pytest.approx(dva, abs=1e-9)
        assert dx[PSI + 4 * m + 1] - dx_ideal[PSI + 4 * m + 1] == pytest.approx(dvb, abs=1e-9)


def test_no_current_no_conduction_loss(lossy):
    plant = Plant(lossy)
    dx = np.zeros(N_STATE)
    for sw in ((1, 1, 1, 0, 0, 0), (1, 0, 0, 0, 1, 1)):
        sw6, wk = np.array(sw, dtype=np.int64), np.zeros(kernel.N_WORK)
        kernel.hold_device_drops(plant.state, sw6, plant._mp, plant._vp, wk)
        kernel.derivative(plant.state, sw6, plant._mp, plant._vp, plant._soc_bp, plant._ocv,
                          RoadInput.flat(lossy.tyre).packed, 0, dx, wk)
        assert dx[E_INV_COND] == 0.0


@pytest.mark.parametrize('i_alpha,rise,expected', [
    (40.0, True, 'on+rec'), (40.0, False, 'off'), (-40.0, True, 'off'), (-40.0, False, 'on+rec')])
def test_switching_energy_of_one_commutation(lossy, i_alpha, rise, expected):
    """One period in which leg a of the left inverter changes state with i_a = i_alpha (both
    left motors carry half): the period's switching loss is E_ref |i_a| / I_ref * V_dc / V_ref
    with E_ref = E_on + E_rec (the current moves from a diode to an IGBT) or E_off (from an
    IGBT to a diode), by hand. The energy is drawn at constant power over the period, so RK4
    integrates it exactly (1e-9 relative)."""
    from ev_plant.laws import vector_sequence
    inv = lossy.inverter
    plant = Plant(lossy)
    plant.state[:] = with_stator_currents(
        plant, [(0.5 * i_alpha, 0.0), (0.0, 0.0), (0.5 * i_alpha, 0.0), (0.0, 0.0)])
    v_dc = plant.state[V_C]
    before, after = (0, 1) if rise else (1, 0)          # V0 -> V1 or V1 -> V0 on leg a
    plant.switch_state[:3] = (before, 0, 0)
    e0 = plant.state[E_INV_SW]
    law = vector_sequence([after])
    plant.advance_periods(law, vector_sequence([0]), RoadInput.flat(lossy.tyre), 1)
    e_ref = inv.turn_on_energy_j + inv.recovery_energy_j if expected == 'on+rec' else \
        inv.turn_off_energy_j
    hand = e_ref * abs(i_alpha) / inv.reference_current_a * v_dc / inv.reference_voltage_v
    assert plant.state[E_INV_SW] - e0 == pytest.approx(hand, rel=1e-9)


def test_energy_balance_closes_with_inverter_losses(lossy, tmp_path):
    """DTC + PI on the paper route to 4.5 s (the start, the straight and the regenerative
    step at 4 s) with the lossy inverters: cells = every loss (battery, copper, friction,
    inverter conduction and switching) + work + stored energy, from the bag, within 0.5 % of
    the cells' energy (the issue's bound; observed ~1e-5), and both inverter terms are there."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    r = resolve(Scenario(mechanics='motor_only', duration_s=4.5, plant_params_file=LOSSY))
    m, _d = analyze(run(r, tmp_path / 'l.mcap', progress=False).bag_path)
    e = m.energy
    assert e.inverter_conduction_loss_j > 0.01 * e.copper_loss_j
    assert e.inverter_switching_loss_j > 0.01 * e.copper_loss_j
    assert e.returned_j > 0.0
    assert abs(e.residual_j) <= 0.005 * e.chemical_j, e.residual_j / e.chemical_j

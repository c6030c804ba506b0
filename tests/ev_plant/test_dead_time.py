"""Dead time (ev_common.switching.blanking_error, ev_plant.inverter.blanked_inverter, in the
kernel): the volt-seconds a commutation loses or gains against the closed form t_d V_dc, the
conduction through the diode by hand, the energy balance with it on, and its validation."""
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_plant import kernel, laws
from ev_plant.layout import E_INV_COND, N_STATE, PSI, V_C, WK_B
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from tests.conftest import HAND_INVERTER, replace

T_D = 2.0e-6
SQRT3 = np.sqrt(3.0)


def _stiff_bus_plant(params, dead_time_s, inverter_losses=False):
    """A plant whose stator flux integrates the inverter's voltage alone: R_s ~ 0 (so that
    d psi_s / dt = v_s, whatever the rotor does) and a DC link so large that V_dc stays at the
    battery's voltage to ~1e-7 over the run."""
    p = load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml'))) \
        if inverter_losses else params
    return Plant(replace(p, motor={'r_s_ohm': 1e-12},
                         battery={'dc_link_capacitance_f': 1.0e3},
                         inverter={'dead_time_s': dead_time_s}))


# Each case: a vector pair applied period after period, and the stator-flux change (alpha,
# beta) of one commutation that moves a pole against its current, in units of t_d V_dc:
# - V1 / V0: leg a rises each V1 period with i_a > 0, so its pole stays at the negative rail
#   for t_d: v_a0 loses t_d V_dc, v_alpha = (2 v_a0 - v_b0 - v_c0) / 3 loses 2/3 of it; its
#   falls follow the current at once (the lower diode takes it);
# - V4 / V0: legs b and c rise with i_b, i_c > 0 (i_a < 0): each loses t_d V_dc, which
#   raises v_alpha by 2/3 and leaves v_beta;
# - V7 / V6: leg b falls each V6 period with i_b < 0, so its pole stays at V_dc for t_d:
#   v_b0 gains t_d V_dc, v_alpha -1/3 and v_beta +1/sqrt(3) of it.
@pytest.mark.parametrize('vectors,per_commutation', [
    ((1, 0), (-2.0 / 3.0, 0.0)),
    ((4, 0), (2.0 / 3.0, 0.0)),
    ((6, 7), (-1.0 / 3.0, 1.0 / SQRT3)),
])
def test_dead_time_volt_seconds_equal_the_closed_form(params, vectors, per_commutation):
    """A vector pair from rest, with and without a 2 us dead time: over N pairs after the
    first two (once the currents have their signs: a commutation without current costs
    nothing), the front-left motor's stator flux moves by N times the closed-form
    volt-seconds of one commutation against the current more with dead time than without.
    Relative tolerance 1e-5: V_dc moves by ~1e-7 and R_s i by ~1e-10 of the flux over the run;
    the rest is rounding."""
    road = RoadInput.flat(params.tyre)
    n_pairs = 40
    moved = {}
    for t_d in (0.0, T_D):
        plant = _stiff_bus_plant(params, t_d)
        law = laws.vector_sequence(vectors)
        law_r = law.copy()
        plant.advance_periods(law, law_r, road, 4)
        psi0 = plant.state[PSI:PSI + 2].copy()
        samples = plant.advance_periods(law, law_r, road, 2 * n_pairs)
        moved[t_d] = plant.state[PSI:PSI + 2] - psi0
        v_dc = float(np.mean(samples['v_dc_v']))
    expected = n_pairs * T_D * v_dc * np.array(per_commutation)
    assert moved[T_D] - moved[0.0] == pytest.approx(expected, rel=1e-5, abs=1e-12)
    # the flux did move: the error is t_d / T_s = 4 % of the active vector's volt-seconds
    assert np.linalg.norm(moved[0.0]) > 10 * np.linalg.norm(expected)


def test_blanking_conducts_through_the_diode(params):
    """One derivative of the left inverter in (1, 0, 0) feeding fl (30, -20 A) and rl (25,
    10 A) alpha-beta, leg a blanked for b = t_d / T_s of the period: i_a = 55 A flows through
    the lower diode while blanked and the upper IGBT otherwise, legs b and c (i < 0) through
    their lower IGBTs. Conduction loss and the motors' voltage against the hand computation:
    loss = ((1 - b) v_CE(i_a) + b v_F(i_a)) i_a + v_CE(|i_b|) |i_b| + v_CE(|i_c|) |i_c|, and
    v_a0 lower by b V_dc + b (v_F - v_CE) than without blanking, so v_alpha by 2/3 of that and
    v_beta unchanged (1e-9: the same arithmetic in another order)."""
    p = replace(params, inverter={**HAND_INVERTER, 'dead_time_s': T_D})
    inv = p.inverter
    plant = Plant(p)
    for m, (ia, ib) in enumerate([(30.0, -20.0), (0.0, 0.0), (25.0, 10.0), (0.0, 0.0)]):
        mp = p.motors[m]
        plant.state[PSI + 4 * m:PSI + 4 * m + 4] = (mp.l_s_h * ia, mp.l_s_h * ib,
                                                    mp.l_m_h * ia, mp.l_m_h * ib)
    a = plant.arrays(RoadInput.flat(p.tyre))
    sw6 = np.array([1, 0, 0, 0, 0, 0], dtype=np.int64)
    b = T_D / p.sim.ts_s
    dx = {}
    for blank in (0.0, b):
        wk = np.zeros(kernel.N_WORK)
        kernel.hold_device_drops(a.state, sw6, a.motors, a.vehicle, wk)
        wk[WK_B] = -blank           # the rise of leg a against i_a > 0 (blanking_error)
        dx[blank] = np.zeros(N_STATE)
        kernel.derivative(a.state, sw6, a.motors, a.vehicle, a.soc_breakpoints, a.ocv_v,
                          a.road, 0, dx[blank], wk)
    i_a, i_b, i_c = 55.0, -27.5 - 5.0 * SQRT3, -27.5 + 5.0 * SQRT3

    def v_ce(i):
        return inv.igbt_threshold_v + inv.igbt_slope_ohm * abs(i)

    def v_f(i):
        return inv.diode_threshold_v + inv.diode_slope_ohm * abs(i)
    loss = ((1 - b) * v_ce(i_a) + b * v_f(i_a)) * i_a + v_ce(i_b) * abs(i_b) \
        + v_ce(i_c) * abs(i_c)
    assert dx[b][E_INV_COND] == pytest.approx(loss, rel=1e-9)
    d_va0 = -b * a.state[V_C] - b * (v_f(i_a) - v_ce(i_a))
    for m in (0, 2):
        assert dx[b][PSI + 4 * m] - dx[0.0][PSI + 4 * m] == pytest.approx(2 / 3 * d_va0,
                                                                          rel=1e-9)
        assert dx[b][PSI + 4 * m + 1] == pytest.approx(dx[0.0][PSI + 4 * m + 1], abs=1e-9)


def test_energy_balance_closes_with_dead_time():
    """A V/f start with the lossy inverters, without and with a 2 us dead time: battery =
    losses + stored energy. The DC current is sum s_eff i_k, so the blanking costs no energy
    outside the ledger: the residual with dead time stays within 1e-6 of the terminal energy
    of the ideal-switching run's (both ~2e-6 here: RK4's error on the V/f start at h = ts,
    the same in both; they differ by ~1e-7)."""
    lossy = load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml',
                                        'dead_time.plant.yaml')))
    assert lossy.inverter.dead_time_s == T_D
    residual = {}
    for p in (replace(lossy, inverter={'dead_time_s': 0.0}), lossy):
        plant = Plant(p)
        x0 = plant.state.copy()
        up = laws.vf_sigma_delta(0.0, 20.0, 0.3, laws.RATED_VOLTS_PER_HZ, 10.0, p.sim.ts_s)
        plant.advance(up, up.copy(), RoadInput.flat(p.tyre), n_ticks=400)
        led = plant.energy_ledger(since=x0)
        assert led.inverter_conduction_j > 0.0 and led.inverter_switching_j > 0.0
        residual[p.inverter.dead_time_s] = led.residual_j / led.terminal_out_j
    assert abs(residual[0.0]) < 1e-5
    assert residual[T_D] == pytest.approx(residual[0.0], abs=1e-6)


def test_dead_time_must_be_shorter_than_the_switching_period(params):
    with pytest.raises(ConfigError, match='inverter.dead_time_s: must be shorter than'):
        replace(params, inverter={'dead_time_s': params.sim.ts_s})
    with pytest.raises(ConfigError, match='dead_time_s: must be >= 0'):
        replace(params, inverter={'dead_time_s': -1e-6})

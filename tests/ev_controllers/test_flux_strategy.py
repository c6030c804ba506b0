"""The loss-minimising flux strategy (ev_controllers.flux): its optimum against a brute-force
minimisation on the phasor equivalent circuit, its limits, pre-magnetisation and parking, and
its hold on the speed loop inside the inverter controller."""
import dataclasses
import math

import numpy as np
import pytest

from ev_common.config import config_dir
from ev_controllers.flux import FluxStrategy, loss_minimising_flux_wb
from ev_controllers.inverter_controller import InverterController
from ev_controllers.params import load_inverter_controller_params

TC_S = 1e-3


@pytest.fixture(scope='module')
def params():
    files = ':'.join(str(config_dir() / f) for f in ('controllers.yaml',
                                                      'controllers_loss_min_flux.yaml'))
    return load_inverter_controller_params(files)


def phasor_losses(fp, m, torque, omega_m, psi_m_mag):
    """Copper + iron loss (W) of the T-circuit at torque ``torque`` with the air-gap flux
    ``psi_m_mag`` (peak Wb), solved with complex phasors at the slip that gives the torque:
    an independent route to the losses (no rotor-flux frame, no closed form); ``m`` is the
    controller's machine (the dtc section), ``fp`` its iron-loss model."""
    lls, llr, lm = m.l_s_h - m.l_m_h, m.l_r_h - m.l_m_h, m.l_m_h
    r_s, pp = m.r_s_ohm, m.pole_pairs
    w_r = pp * omega_m

    def torque_at(w_sl):
        # rotor branch of the circuit in the synchronous frame: E = j w_e psi_m drives
        # I_r = -j w_sl psi_m / (R_r + j w_sl L_lr) (per unit of slip: E s / w_e)
        i_r = -1j * w_sl * psi_m_mag / (m.r_r_ohm + 1j * w_sl * llr)
        # T = 1.5 p (psi_m x i_s) = 1.5 p Im(conj(psi_m) i_s) with i_s = i_m - i_r
        i_s = psi_m_mag / lm - i_r
        return 1.5 * pp * (psi_m_mag * i_s).imag, i_s, i_r

    lo, hi = 0.0, 200.0          # bisection on the slip frequency (rad/s), torque increasing
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if torque_at(mid)[0] < torque:
            lo = mid
        else:
            hi = mid
    w_sl = 0.5 * (lo + hi)
    t_got, i_s, i_r = torque_at(w_sl)
    if t_got < 0.999 * torque:          # beyond this flux's breakdown torque
        return math.inf, math.nan
    psi_s = lls * i_s + psi_m_mag
    f = (w_r + w_sl) / (2 * math.pi)
    p_cu = 1.5 * (r_s * abs(i_s) ** 2 + m.r_r_ohm * abs(i_r) ** 2)
    p_fe = (fp.iron_hysteresis_w_per_hz_wb2 * f + fp.iron_eddy_w_per_hz2_wb2 * f * f) \
        * abs(psi_s) ** 2
    return p_cu + p_fe, abs(psi_s)


@pytest.mark.parametrize('torque,omega_m', [(5.0, 40.0), (15.0, 80.0), (30.0, 110.0)])
def test_optimum_equals_a_brute_force_minimum_of_the_phasor_circuit(params, torque, omega_m):
    """The closed-form flux of the strategy (below its limits) is the minimum of copper + iron
    loss over a 2000-point air-gap flux grid of the phasor circuit: its loss within 1 % of the
    grid's minimum and its flux within 0.5 % (observed 0.08 %: the closed form neglects the
    slip in the iron loss's frequency, a few per cent of f, on a loss that is flat near its
    minimum; the grid's step is 0.05 %)."""
    fp, m = params.flux, params.dtc
    wide = dataclasses.replace(fp, minimum_flux_wb=1e-3)
    psi_s = loss_minimising_flux_wb(wide, m, 5.0, torque, omega_m)
    assert psi_s < 5.0 * 0.99                           # inside the limits
    grid = np.linspace(0.05, 1.5, 2000)
    losses = [lp for lp in (phasor_losses(fp, m, torque, omega_m, g) for g in grid)
              if math.isfinite(lp[0])]
    best = min(losses)
    # the loss at the strategy's stator flux: find the air-gap flux that gives it
    at = min(losses, key=lambda lp: abs(lp[1] - psi_s))
    assert at[0] == pytest.approx(best[0], rel=0.01)
    assert psi_s == pytest.approx(best[1], rel=0.005)


def test_limits(params):
    """Zero torque gives the floor, a large torque the rated ceiling."""
    fp, m = params.flux, params.dtc
    rated = params.dtc.flux_reference_wb
    assert loss_minimising_flux_wb(fp, m, rated, 0.0, 50.0) == fp.minimum_flux_wb
    assert loss_minimising_flux_wb(fp, m, rated, 150.0, 50.0) == rated
    assert loss_minimising_flux_wb(fp, m, rated, -150.0, 50.0) == rated


def test_parking_premagnetisation_and_rate_limit(params):
    """A run starts parked (flux 0, torque 0) while no speed is asked; a speed reference ends
    it with premagnetisation_s of the magnetising torque at the floor flux; then the
    reference moves by at most rate_limit * Tc per tick; parked again after standstill_hold_s
    at rest with no torque, and magnetised again (toward the speed asked) when it leaves."""
    fp = params.flux
    s = FluxStrategy(fp, params.dtc, params.dtc.flux_reference_wb, 1.0, TC_S)
    assert [s.held_torque(0.0, 0.0, 0.0) for _ in range(5)] == [0.0] * 5
    assert s.flux_reference_wb == 0.0
    n_pre = round(fp.premagnetisation_s / TC_S)
    held = [s.held_torque(10.0, 0.0, 0.0) for _ in range(n_pre + 1)]
    assert held == [fp.premagnetisation_torque_n_m] * n_pre + [None]
    assert s.flux_reference_wb == fp.minimum_flux_wb
    refs = [s.reference(150.0, 10.0) for _ in range(200)]
    steps = np.diff([fp.minimum_flux_wb, *refs])
    assert np.max(steps) <= fp.rate_limit_wb_per_s * TC_S * (1 + 1e-12)
    assert refs[-1] == params.dtc.flux_reference_wb
    n_hold = round(fp.standstill_hold_s / TC_S)
    parked = [s.held_torque(0.0, 0.0, 0.0) for _ in range(n_hold + 1)]
    assert parked[:n_hold - 1] == [None] * (n_hold - 1) and parked[-1] == 0.0
    assert s.flux_reference_wb == 0.0
    again = [s.held_torque(-5.0, 0.0, 0.0) for _ in range(n_pre + 1)]
    assert again == [-fp.premagnetisation_torque_n_m] * n_pre + [None]


def test_controller_holds_the_speed_loop_while_magnetising(params):
    """Inside the inverter controller: the magnetising torque and the floor flux in the
    command during pre-magnetisation, then the speed loop's torque with the strategy's flux."""
    ctl = InverterController(params, 'left', TC_S, 50e-6)
    names = ctl.law.params
    n_pre = round(params.flux.premagnetisation_s / TC_S)
    for _ in range(n_pre):
        cmd = ctl.tick(20.0, 0.0, 0.0)
        assert cmd[0] == cmd[1] == params.flux.premagnetisation_torque_n_m
        assert cmd[2] == params.flux.minimum_flux_wb
    cmd = ctl.tick(20.0, 0.0, 0.0)
    assert cmd[0] > params.flux.premagnetisation_torque_n_m
    assert cmd[2] == pytest.approx(params.flux.minimum_flux_wb
                                   + params.flux.rate_limit_wb_per_s * TC_S)
    assert len(names) + 2 == len(cmd)


def test_rated_strategy_is_the_paper_constant():
    """The default strategy leaves the law's flux reference at dtc.flux_reference_wb."""
    p = load_inverter_controller_params()
    ctl = InverterController(p, 'left', TC_S, 50e-6)
    assert ctl.flux is None
    for _ in range(50):
        cmd = ctl.tick(20.0, 0.0, 0.0)
    assert cmd[2] == p.dtc.flux_reference_wb and cmd[0] != 0.0


def test_bad_strategy_is_named(params):
    from ev_common.config import ConfigError
    with pytest.raises((ConfigError, ValueError), match='flux strategy'):
        dataclasses.replace(params.flux, strategy='max_torque')

"""The DTC family's current limit and derating (ev_controllers.dtc, step 6) against independent
references: the machine's steady state solved from its flux-linkage equations, the plant's
currents and torques, and the module's rating."""
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_controllers import dtc as D
from ev_controllers.params import load_inverter_controller_params

LIMIT_OVERLAY = 'controllers_current_limit.yaml'


def circuit_limited_torque(psi_s, i_max, p):
    """The most steady-state torque at stator flux ``psi_s`` with |i_s| <= ``i_max``, by a
    second method: for each slip frequency of a fine grid the cage's phasor equations
    psi_s = L_s i_s + L_m i_r, 0 = R_r i_r + j w_sl (L_m i_s + L_r i_r) solved as a linear
    system, T = 3/2 p Im(conj(psi_s) i_s), the largest T whose current is within the limit
    on the stable side of the torque maximum (w_sl up to the breakdown slip)."""
    w_bd = p.r_r_ohm / (p.sigma * p.l_r_h)
    best = 0.0
    for w_sl in np.linspace(0.0, w_bd, 20001):
        a = np.array([[p.l_s_h, p.l_m_h],
                      [1j * w_sl * p.l_m_h, p.r_r_ohm + 1j * w_sl * p.l_r_h]])
        i_s, _i_r = np.linalg.solve(a, np.array([psi_s, 0.0], dtype=complex))
        if abs(i_s) <= i_max:
            best = max(best, 1.5 * p.pole_pairs * (np.conj(psi_s) * i_s).imag)
    return best


@pytest.fixture(scope='module')
def dtc_params():
    return load_inverter_controller_params().dtc


@pytest.mark.parametrize('psi_s,i_max', [(0.95, 40.0), (0.95, 100.0), (0.6, 30.0),
                                         (1.3, 60.0), (0.2, 100.0), (0.95, 14.0)])
def test_the_current_limited_torque_is_the_circuits_steady_state(dtc_params, psi_s, i_max):
    """The closed form against the circuit solved slip by slip: at rated flux with the rated
    and the overlay's current, at a low and a high flux, where the breakdown comes before the
    limit (0.2 Wb, 100 A: the breakdown torque), and where the flux alone takes the current
    (0.95 Wb needs 14.6 A at no load: 0). Tolerance 0.2 % (and 0.01 N m): the grid's 20001
    slips resolve the maximum to ~1e-4 of T."""
    p = dtc_params
    closed = D.current_limited_torque(psi_s, i_max, p.pole_pairs, p.l_s_h, p.sigma)
    second = circuit_limited_torque(psi_s, i_max, p)
    assert closed == pytest.approx(second, rel=2e-3, abs=1e-2), (closed, second)
    if psi_s / p.l_s_h >= i_max:
        assert closed == 0.0


def _run(tmp_path, name, overlays, duration_s, plant_overlay=None, torque_controller=None):
    from ev_rig.analysis.metrics import load_run
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    c = config_dir()
    ctl = os.pathsep.join([str(c / 'controllers.yaml'), *map(str, overlays)])
    plant = None if plant_overlay is None else os.pathsep.join(
        [str(c / 'plant.yaml'), str(plant_overlay)])
    r = resolve(Scenario(route='paper_route', mechanics='motor_only', duration_s=duration_s,
                         controllers_file=ctl, plant_params_file=plant,
                         torque_controller=torque_controller))
    return load_run(run(r, tmp_path / f'{name}.mcap', progress=False).bag_path)


def _peak_current(d, wheel):
    return float(np.max(np.hypot(d.sample(f'i_s_alpha_a_{wheel}'),
                                 d.sample(f'i_s_beta_a_{wheel}'))))


@pytest.mark.parametrize('torque', ['dtc', 'dtfc', 'dtnc'])
def test_the_limit_holds_every_motors_current_through_the_magnetising_start(tmp_path, torque):
    """The paper route's start from zero flux: without a limit DTC builds the stator flux in
    ~10 ms while the rotor flux lags by tau_r = 0.3 s, and the plant's currents reach more
    than 3 x 100 A (observed 316 A); with the overlay's 100 A every motor's current, as the
    plant integrates it, stays within 2 % of the limit (the override predicts one period
    ahead by Euler with the last period's back-EMF, the plant integrates by RK4: observed
    99.9 A), and the overrides are counted in the law state; for each law of the family."""
    free = _run(tmp_path, 'free', [], 0.1, torque_controller=torque)
    limited = _run(tmp_path, 'limited', [config_dir() / LIMIT_OVERLAY], 0.1,
                   torque_controller=torque)
    for w in ('fl', 'fr', 'rl', 'rr'):
        assert _peak_current(free, w) > 300.0
        assert _peak_current(limited, w) <= 1.02 * 100.0
    for side in ('left', 'right'):
        assert free.law_state[side]['current_overrides'][-1] == 0
        assert limited.law_state[side]['current_overrides'][-1] > 0
    # the flux still builds, at the pace the limited current allows (tau_r L_m I_max)
    assert float(np.max(limited.sample('psi_s_wb_fl'))) > 0.9


def test_derating_holds_the_motors_torque_at_the_derated_limit(tmp_path):
    """A winding at 150 C (the plant's thermal network started there) and a derating from
    100 C over 55 K: the factor is 1 - (T_w - 100) / 55 ~ 0.09 and the torque limit 0.09 x
    the circuit's torque at 0.95 Wb and 100 A less the ripple's headroom (one period's
    current step (2/3) V_dc Ts / (sigma L_s), ~11 A: ~21 N m), below the ~45 N m the start
    ramp asks. The recorded limit over the recorded factor is that circuit torque within
    0.5 % (the circuit's grid, and the bus voltage taken as the run's mean: it moves the
    step by ~0.2 A, the torque by < 0.3 %). A second method for the torque: the same start
    with no law limit and the speed loop's own torque limit set to that derated limit; over
    0.3-1 s, where
    both references are held at the limit, the plant's mean motor torque (per switching
    period) agrees within 1 % (the derated limit drifts by < 0.5 % as the winding warms by
    < 0.1 K; DTC's own offset from its reference, ~2 N m low here, is the same in both)."""
    hot = tmp_path / 'hot.plant.yaml'
    hot.write_text('plant:\n  ros__parameters:\n    motor_thermal:\n'
                   '      ambient_temperature_degc: 150.0\n')
    derate = tmp_path / 'derate.yaml'
    derate.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                      '      winding_derating_start_degc: 100.0\n'
                      '      winding_derating_span_k: 55.0\n')
    d = _run(tmp_path, 'derated', [config_dir() / LIMIT_OVERLAY, derate], 1.0,
             plant_overlay=hot)
    p = load_inverter_controller_params().dtc
    ts_s = float(d.metadata['rig.plant']['sim']['ts_s'])
    step = 2.0 / 3.0 * float(np.mean(d.state['v_dc_v'])) * ts_s / (p.sigma * p.l_s_h)
    assert 10.0 < step < 12.5
    t_i = circuit_limited_torque(p.flux_reference_wb, 100.0 - step, p)
    law = d.law_state['left']
    f = law['derating_front']
    assert 1.0 - 50.0 / 55.0 - 0.004 < float(np.min(f))
    assert float(np.max(f)) <= 1.0 - 50.0 / 55.0 + 1e-12
    limit = law['torque_limit_n_m_front']
    assert float(np.mean(limit / f)) == pytest.approx(t_i, rel=5e-3)
    n = len(d.t_cmd)
    window = (d.t_cmd >= 0.3) & (d.t_cmd < 1.0)
    assert np.all(d.torque_ref[:n, 0][window] > limit[:n][window])    # the limit binds
    assert law['torque_limited_periods'][-1] > 0
    loop_limit = tmp_path / 'loop_limit.yaml'
    loop_limit.write_text('/**/inverter_controller:\n  ros__parameters:\n    speed_pi:\n'
                          f'      torque_limit_n_m: {float(np.mean(limit[:n][window]))!r}\n')
    e = _run(tmp_path, 'loop_limited', [loop_limit], 1.0, plant_overlay=hot)

    def mean_torque(run):
        t = run.sample('t_s')
        return float(np.mean(run.sample('torque_n_m_fl')[(t >= 0.3) & (t < 1.0)]))
    assert np.all(e.torque_ref[:n, 0][window] == pytest.approx(np.mean(limit[:n][window])))
    assert mean_torque(d) == pytest.approx(mean_torque(e), rel=0.01)


def test_a_limit_above_the_modules_rating_is_a_named_error(tmp_path):
    """The two motors of a side share each leg of one module: 2 x 120 A > the plant's rated
    200 A is refused before anything runs, naming both keys."""
    from ev_rig.compose.scenario import Scenario, resolve
    over = tmp_path / 'over.yaml'
    over.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                    '      current_limit_a: 120.0\n')
    c = config_dir()
    ctl = os.pathsep.join([str(c / 'controllers.yaml'), str(over)])
    with pytest.raises(ConfigError, match='current_limit_a 120 A.*rated_current_a 200 A'):
        resolve(Scenario(route='paper_route', duration_s=0.1, controllers_file=ctl))


def test_derating_without_a_current_limit_is_a_named_error(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                   '      winding_derating_span_k: 25.0\n')
    ctl = os.pathsep.join([str(config_dir() / 'controllers.yaml'), str(bad)])
    with pytest.raises(ConfigError, match='winding_derating_span_k.*current_limit_a'):
        load_inverter_controller_params(ctl)


def test_the_junctions_derate_the_torque_limit(tmp_path):
    """A plant whose junctions follow the losses (the datasheet part, coupled) and a derating
    by the inverter's hottest junction from 70 C over 100 K: at every tick the law's factor is
    clip(1 - (T_j - 70) / 100, 0, 1) of the hottest of the side's legs' IGBT and diode
    junctions as /plant/state records them (exact: the junctions change at the ticks'
    starts, the law reads them in its measurement through the tick), below 1 once the start
    has heated them."""
    from ev_rig.analysis.metrics import load_run
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    c = config_dir()
    derate = tmp_path / 'derate.yaml'
    derate.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                      '      junction_derating_start_degc: 70.0\n'
                      '      junction_derating_span_k: 100.0\n')
    plant = os.pathsep.join(str(c / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml',
                                                 'junction_temperature.plant.yaml'))
    ctl = os.pathsep.join([str(c / 'controllers.yaml'), str(c / LIMIT_OVERLAY), str(derate)])
    r = resolve(Scenario(route='paper_route', mechanics='motor_only', duration_s=0.3,
                         plant_params_file=plant, controllers_file=ctl))
    d = load_run(run(r, tmp_path / 'j.mcap', progress=False).bag_path)
    n = len(d.t_cmd)
    t_j = np.max([d.state[f'{dev}_junction_temperature_degc_left_{leg}'][1:n + 1]
                  for dev in ('igbt', 'diode') for leg in 'abc'], axis=0)
    f = np.clip(1.0 - (t_j - 70.0) / 100.0, 0.0, 1.0)
    np.testing.assert_allclose(d.law_state['left']['derating_front'][:n], f, rtol=0, atol=1e-12)
    assert float(np.min(f)) < 0.9


def test_a_junction_derating_without_coupled_junctions_is_a_named_error(tmp_path):
    from ev_rig.compose.scenario import Scenario, resolve
    c = config_dir()
    derate = tmp_path / 'derate.yaml'
    derate.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                      '      junction_derating_span_k: 20.0\n')
    ctl = os.pathsep.join([str(c / 'controllers.yaml'), str(c / LIMIT_OVERLAY), str(derate)])
    with pytest.raises(ConfigError, match='junction_derating_span_k.*inverter_thermal.coupled'):
        resolve(Scenario(duration_s=0.1, controllers_file=ctl))

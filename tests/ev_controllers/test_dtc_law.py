"""The conventional DTC law against independent references: the published switching table,
the sector geometry, the voltage-model integral in closed form, the torque rule and VMSC."""
import math

import numpy as np
import pytest

from ev_common.switching import MS_MOTOR, MS_VDC, MS_VDC_MEAN, N_MEAS, vector_index
from ev_controllers import dtc as D
from ev_controllers.params import load_inverter_controller_params

# Takahashi & Noguchi (1986) / Buja & Kazmierkowski (2004) Table: rows (flux, torque) states,
# columns sectors 1..6; written out by hand here, independently of ev_controllers.dtc.
TAKAHASHI = {
    (1, 1): (2, 3, 4, 5, 6, 1),
    (1, 0): (7, 0, 7, 0, 7, 0),
    (1, -1): (6, 1, 2, 3, 4, 5),
    (0, 1): (3, 4, 5, 6, 1, 2),
    (0, 0): (0, 7, 0, 7, 0, 7),
    (0, -1): (5, 6, 1, 2, 3, 4),
}
TS = 5e-5


@pytest.fixture(scope='module')
def law():
    return D.dtc(load_inverter_controller_params().dtc, TS)


def run_once(law, psi_front, t_refs, master_mode=0, i_front=(0.0, 0.0, 0.0)):
    """One law call with the front motor's flux estimate set by hand (state 'not started', so
    the estimator does not integrate) and the given phase currents; returns the vector."""
    law = law.copy()
    law.params[D.P_MASTER_MODE] = master_mode
    law.params[D.P_T_REF:D.P_T_REF + 2] = t_refs
    law.state[D.S_PSI:D.S_PSI + 2] = psi_front
    law.state[D.S_PSI + 2:D.S_PSI + 4] = psi_front
    meas = np.zeros(N_MEAS)
    meas[MS_VDC] = meas[MS_VDC_MEAN] = 600.0
    meas[MS_MOTOR:MS_MOTOR + 3] = i_front
    meas[MS_MOTOR + 4:MS_MOTOR + 7] = i_front
    out = np.zeros(3, dtype=np.int64)
    law.fn(law.state, law.params, law.table, meas, out)
    return vector_index(*out), law


@pytest.mark.parametrize('flux_state', (1, 0))
@pytest.mark.parametrize('torque_state', (1, 0, -1))
@pytest.mark.parametrize('sector', range(1, 7))
def test_switching_table_is_takahashi(law, flux_state, torque_state, sector):
    """All 36 combinations, through the compiled law: the flux estimate at the sector centre
    with its magnitude outside the flux band on the side that sets the flux state, currents
    zero (estimated torque 0) and torque references that set the torque state."""
    psi_ref = law.params[D.P_PSI_REF]
    band = law.params[D.P_PSI_BAND]
    mag = psi_ref + (-2.0 if flux_state == 1 else 2.0) * band
    angle = (sector - 1) * math.pi / 3
    t_ref = 10.0 * torque_state     # 0 stays inside the +/-0.5 N m band: state 0
    vector, after = run_once(law, (mag * math.cos(angle), mag * math.sin(angle)),
                             (t_ref, t_ref))
    assert after.state[D.S_SECTOR] == sector
    assert after.state[D.S_C_PHI] == flux_state
    assert after.state[D.S_C_T_COMBINED] == torque_state
    assert vector == TAKAHASHI[(flux_state, torque_state)][sector - 1]


def test_switching_table_array_is_takahashi():
    for (f, t), row in TAKAHASHI.items():
        assert tuple(D.SWITCHING_TABLE[f, t + 1]) == row


@pytest.mark.parametrize('deg,sector', [(0, 1), (29.9, 1), (30.1, 2), (89.9, 2), (90.1, 3),
                                        (150.1, 4),
                                        (180, 4), (-29.9, 1), (-30.1, 6), (240, 5), (330.1, 1)])
def test_sector_boundaries(deg, sector):
    """Sector k spans (k - 1) * 60 +/- 30 degrees."""
    a = math.radians(deg)
    assert D.sector_of(math.cos(a), math.sin(a)) == sector


# crisp torque rule, written out: paper Table 1 made symmetric (module docstring of dtc)
RULE = {(1, 1): 1, (1, 0): 1, (1, -1): 0, (0, 1): 1, (0, 0): 0, (0, -1): -1,
        (-1, 1): 0, (-1, 0): -1, (-1, -1): -1}


@pytest.mark.parametrize('c_front,c_rear', list(RULE))
def test_torque_rule(law, c_front, c_rear):
    _v, after = run_once(law, (law.params[D.P_PSI_REF], 0.0), (10.0 * c_front, 10.0 * c_rear))
    assert (after.state[D.S_C_T], after.state[D.S_C_T + 1]) == (c_front, c_rear)
    assert after.state[D.S_C_T_COMBINED] == RULE[(c_front, c_rear)]


def test_torque_comparator_hysteresis():
    """+1 at e >= b, held while 0 < e < b, back to 0 when e crosses zero; mirror for -1."""
    b = 0.5
    seq = [(0.0, 0.0), (0.6, 1.0), (0.3, 1.0), (0.0, 0.0), (-0.3, 0.0), (-0.5, -1.0),
           (-0.1, -1.0), (0.1, 0.0)]
    c = 0.0
    for e, expected in seq:
        c = D._torque_comparator(c, e, b)
        assert c == expected, (e, c)


#: A constructed sequence of (front, rear) torque errors (N m, band 0.5) and, worked out by
#: hand from the comparator rule above, the two states after each and whether they conflict.
CONFLICT_SEQUENCE = [
    ((1.0, 1.0), (1, 1), False),
    ((0.2, -0.6), (1, -1), True),       # front held inside the band, rear down
    ((-0.1, -0.1), (0, -1), True),      # front crosses zero; rear held: 0 against -1
    ((0.0, 0.0), (0, 0), False),        # rear's zero crossing
    ((0.6, 0.3), (1, 0), True),         # one asks for more, the other to hold
    ((0.3, 0.6), (1, 1), False),
    ((-0.7, 0.4), (-1, 1), True),       # opposite actions
    ((-0.7, -0.7), (-1, -1), False),
]


def test_conflicts_are_counted_period_by_period(law):
    """torque_conflicts counts exactly the periods whose two torque states differ, one at 0
    and the other at +/-1 included, on the constructed sequence; in mean mode (one error for
    both) there is none."""
    for mode, expected in ((0.0, sum(c for _e, _s, c in CONFLICT_SEQUENCE)), (2.0, 0)):
        state, params = law.state.copy(), law.params.copy()
        params[D.P_MASTER_MODE] = mode
        for k, ((e1, e2), states, conflict) in enumerate(CONFLICT_SEQUENCE):
            before = state[D.S_CONFLICTS]
            state[D.S_T_EST:D.S_T_EST + 2] = 0.0
            params[D.P_T_REF:D.P_T_REF + 2] = e1, e2
            D.torque_comparators(state, params)
            if mode == 0.0:
                assert tuple(state[D.S_C_T:D.S_C_T + 2]) == states, k
                assert state[D.S_CONFLICTS] - before == conflict, k
        assert state[D.S_CONFLICTS] == expected == (4 if mode == 0.0 else 0)


def test_voltage_model_closed_form(law):
    """Zero currents, V1 held at V_dc: psi_alpha after n periods is n Ts (2/3) V_dc exactly
    without leak; with leak w_c the discrete recursion psi[n] = (1 - Ts w_c) psi[n-1] + Ts v
    has the closed form v/w_c (1 - (1 - Ts w_c)^n)."""
    for leak in (0.0, 2.0):
        lw = law.copy()
        lw.params[D.P_LEAK] = leak
        lw.state[D.S_VECTOR] = 1          # V1 applied before every call
        meas = np.zeros(N_MEAS)
        meas[MS_VDC] = meas[MS_VDC_MEAN] = 600.0
        out = np.zeros(3, dtype=np.int64)
        n = 400
        for _ in range(n + 1):              # the first call only starts the estimator
            D.dtc_estimate(lw.state, lw.params, meas)
            lw.state[D.S_VECTOR] = 1
        v = 2.0 / 3.0 * 600.0
        expected = n * TS * v if leak == 0.0 else v / leak * (1 - (1 - TS * leak) ** n)
        assert lw.state[D.S_PSI] == pytest.approx(expected, rel=1e-12)
        assert lw.state[D.S_PSI + 1] == pytest.approx(0.0, abs=1e-12)
        del out


def test_estimated_torque_formula(law):
    """T = 3/2 p (psi_alpha i_beta - psi_beta i_alpha) with i_beta from the phase currents."""
    i_a, i_b, i_c = 0.0, 10.0 * math.sqrt(3) / 2, -10.0 * math.sqrt(3) / 2   # i_beta = 10 A
    _v, after = run_once(law, (0.9, 0.0), (0.0, 0.0), i_front=(i_a, i_b, i_c))
    p = law.params[D.P_POLE_PAIRS]
    assert after.state[D.S_T_EST] == pytest.approx(1.5 * p * 0.9 * 10.0, rel=1e-12)


def test_vmsc_master_is_lower_torque_with_guard_and_dwell(law):
    """The master moves to the motor with the lower |T| only when it is lower by more than
    the guard and the master has held for the dwell; a difference inside the guard, however
    long, never moves it (no chatter)."""
    lw = law.copy()
    lw.params[D.P_MASTER_MODE] = -1
    guard = lw.params[D.P_GUARD]
    dwell = int(lw.params[D.P_DWELL])
    st = lw.state
    st[D.S_MASTER] = 0
    st[D.S_DWELL] = 0
    st[D.S_T_EST], st[D.S_T_EST + 1] = 20.0, 20.0 - 0.9 * guard
    for _ in range(10 * dwell):
        assert D.vmsc_master(st, lw.params) == 0
    st[D.S_DWELL] = 0
    st[D.S_T_EST + 1] = 20.0 - 1.5 * guard
    masters = [D.vmsc_master(st, lw.params) for _ in range(dwell + 2)]
    assert masters[:dwell] == [0] * dwell
    assert masters[dwell] == 1 and st[D.S_MASTER_CHANGES] == 1
    # braking: lowest |T| again, not the most negative torque
    st[D.S_DWELL] = dwell
    st[D.S_T_EST], st[D.S_T_EST + 1] = -5.0, -30.0
    assert D.vmsc_master(st, lw.params) == 0


def test_max_flux_master_is_the_larger_flux_with_band_and_dwell(law):
    """max_flux: the master moves to the motor with the larger estimated |psi| only when it is
    larger by more than the flux half band and the master has held for the dwell; torques do
    not matter (a braking motor with the larger flux is the master too)."""
    lw = law.copy()
    lw.params[D.P_MASTER_MODE] = D.MASTER_MODES['max_flux']
    band = lw.params[D.P_PSI_BAND]
    dwell = int(lw.params[D.P_DWELL])
    st = lw.state
    st[D.S_MASTER] = 0
    st[D.S_DWELL] = 0
    st[D.S_T_EST], st[D.S_T_EST + 1] = 5.0, -150.0
    st[D.S_PSI_MAG], st[D.S_PSI_MAG + 1] = 0.95, 0.95 + 0.9 * band
    for _ in range(10 * dwell):
        assert D.vmsc_master(st, lw.params) == 0
    st[D.S_DWELL] = 0
    st[D.S_PSI_MAG + 1] = 0.95 + 1.5 * band
    masters = [D.vmsc_master(st, lw.params) for _ in range(dwell + 2)]
    assert masters[:dwell] == [0] * dwell
    assert masters[dwell] == 1 and st[D.S_MASTER_CHANGES] == 1
    # the front's flux now larger by more than the band: back to it, after the dwell
    st[D.S_DWELL] = dwell
    st[D.S_PSI_MAG] = 1.2
    assert D.vmsc_master(st, lw.params) == 0


@pytest.mark.parametrize('i_alpha,i_beta', [(40.0, -15.0), (-120.0, 60.0), (0.0, 25.0),
                                             (3.0, 0.0)])
@pytest.mark.parametrize('vector', range(8))
def test_estimator_drop_model_equals_the_plants_inverter(vector, i_alpha, i_beta):
    """The estimator's drop compensation (dtc.device_drop_voltage) against the plant's lossy
    inverter (ev_plant.inverter, a second implementation) when IGBT and diode have the same
    characteristic: the alpha-beta voltage the devices take off equals the plant's difference
    between its lossy and ideal voltages, for every vector and current (1e-12 V: the same
    arithmetic in another order)."""
    from ev_common.switching import VECTOR_SWITCHES
    from ev_controllers.dtc import device_drop_voltage
    from ev_plant import layout as L
    from ev_plant.inverter import (
        alpha_beta_voltage,
        hold_leg,
        lossy_alpha_beta_voltage,
        phase_currents,
    )
    sa, sb, sc = (int(x) for x in VECTOR_SWITCHES[vector])
    v0, r = 0.9, 0.005
    vp = np.zeros(L.N_VP)
    vp[L.VP_INV_ON] = 1.0
    vp[L.VP_INV_VCE0] = vp[L.VP_INV_VF0] = v0
    vp[L.VP_INV_RCE] = vp[L.VP_INV_RF] = r
    wk = np.zeros(L.N_WORK)
    for leg, (s, i) in enumerate(zip((sa, sb, sc), phase_currents(i_alpha, i_beta))):
        hold_leg(s, i, vp, np.zeros(L.N_STATE), wk, leg)
    la, lb, _p = lossy_alpha_beta_voltage(sa, sb, sc, 600.0, i_alpha, i_beta, wk, 0)
    ia, ib = alpha_beta_voltage(sa, sb, sc, 600.0)
    da, db = device_drop_voltage(i_alpha, i_beta, v0, r, 0.0)
    assert da == pytest.approx(la - ia, abs=1e-12)
    assert db == pytest.approx(lb - ib, abs=1e-12)


def test_the_knee_drop_model_is_continuous_through_zero_and_the_sign_model_beyond():
    """With a knee current i_0 the pole drop is V0 i / i_0 + r i inside +/- i_0 (continuous,
    0 at 0, odd) and the sign model V0 + r |i| beyond it; without (0) it jumps by 2 V0."""
    v0, r, knee = 0.825, 0.005, 5.0
    for i in (-40.0, -5.0, 5.0, 12.0, 300.0):
        assert D.pole_drop(i, v0, r, knee) == pytest.approx(math.copysign(v0 + r * abs(i), i),
                                                            rel=1e-15)
    for i in (-4.0, -1e-6, 0.0, 2.5):
        assert D.pole_drop(i, v0, r, knee) == pytest.approx(v0 * i / knee + r * i, abs=1e-15)
    eps = 1e-9
    assert abs(D.pole_drop(eps, v0, r, knee) - D.pole_drop(-eps, v0, r, knee)) < 1e-9
    assert D.pole_drop(eps, v0, r, 0.0) - D.pole_drop(-eps, v0, r, 0.0) == pytest.approx(2 * v0)


@pytest.mark.parametrize('omega_m', [0.0, 3.0, 150.0])
def test_the_current_model_step_is_the_odes_solution(law, omega_m):
    """The blended estimator's current model over one period against RK4 on its ODE with a
    thousand substeps (a second method): d psi_r/dt = (L_m i - psi_r) / tau_r + J p w_m psi_r
    for a held current, from a rotor flux off its steady state (1e-12 Wb)."""
    params = law.params.copy()
    m = load_inverter_controller_params().dtc
    state = np.zeros(D.N_STATE)
    state[D.S_PSI_R:D.S_PSI_R + 2] = 0.3, -0.7
    i = np.array([40.0, 25.0])
    D.current_model_step(state, params, 0, i[0], i[1], omega_m, TS)
    w, inv_tau = m.pole_pairs * omega_m, m.r_r_ohm / m.l_r_h

    def f(psi):
        return (m.l_m_h * i - psi) * inv_tau + w * np.array([-psi[1], psi[0]])
    psi, n = np.array([0.3, -0.7]), 1000
    h = TS / n
    for _ in range(n):
        k1 = f(psi)
        k2 = f(psi + 0.5 * h * k1)
        k3 = f(psi + 0.5 * h * k2)
        k4 = f(psi + h * k3)
        psi = psi + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(state[D.S_PSI_R:D.S_PSI_R + 2], psi, atol=1e-12, rtol=0)


def test_the_blended_estimator_holds_the_plants_flux_where_the_voltage_model_drifts(tmp_path):
    """The paper route's first second (a start from rest, where the back-EMF is small) with
    the controller's stator resistance 30 % high: the voltage model's integrand is wrong by
    0.3 R_s i, and the pure integrator drifts off the plant's flux (observed 0.44 Wb rms: the
    drive loses its flux); blended with the current model below 15 rad/s the estimate stays
    within 0.05 Wb (observed 0.032). The plant's flux is the reference: an independent model of
    the machine."""
    import os

    from ev_common.config import config_dir
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    r_s = load_inverter_controller_params().dtc.r_s_ohm
    err = {}
    for name, cross in (('voltage', 0.0), ('blended', 15.0)):
        overlay = tmp_path / f'{name}.yaml'
        overlay.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                           f'      r_s_ohm: {1.3 * r_s}\n'
                           f'      estimator_crossover_rad_per_s: {cross}\n')
        ctl = os.pathsep.join([str(config_dir() / 'controllers.yaml'), str(overlay)])
        sc = resolve(Scenario(mechanics='motor_only', duration_s=1.0, controllers_file=ctl))
        m, _d = analyze(run(sc, tmp_path / f'{name}.mcap', progress=False).bag_path)
        err[name] = max(mm.estimator_flux_error_rms_wb for mm in m.motors)
    assert err['voltage'] > 0.1 and err['blended'] < 0.05, err


def _estimator_error_without_and_with(tmp_path, plant_files, compensation):
    """The largest estimator flux error (Wb rms, the plant's flux the reference) over the
    paper route's first 2 s on the layered ``plant_files``, with the rig's controllers and
    with the ``compensation`` overlay: {'off': ..., 'on': ...}."""
    import os

    from ev_common.config import config_dir
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    c = config_dir()
    plant = os.pathsep.join(str(c / f) for f in plant_files)
    err = {}
    for name, files in (('off', ('controllers.yaml',)),
                        ('on', ('controllers.yaml', compensation))):
        ctl = os.pathsep.join(str(c / f) for f in files)
        r = resolve(Scenario(mechanics='motor_only', duration_s=2.0, plant_params_file=plant,
                             controllers_file=ctl))
        m, _d = analyze(run(r, tmp_path / f'{name}.mcap', progress=False).bag_path)
        err[name] = max(mm.estimator_flux_error_rms_wb for mm in m.motors)
    return err


def test_drop_compensation_keeps_the_estimate_on_the_plants_flux(tmp_path):
    """The paper route's first 2 s (start from rest, where the back-EMF is small against the
    drops) on the lossy inverter: without compensation the pure-integrator estimate is off
    the plant's flux by more than 0.01 Wb rms; with the drop model it stays within 0.004 Wb
    (observed 0.026 and 0.0013 Wb over the whole route: the remainder is the IGBT/diode
    difference the controller does not know)."""
    err = _estimator_error_without_and_with(
        tmp_path, ('plant.yaml', 'inverter_losses.plant.yaml'),
        'controllers_drop_compensation.yaml')
    assert err['off'] > 0.01 and err['on'] < 0.004, err


@pytest.mark.parametrize('old,new,i_front,i_rear,per_commutation', [
    # leg a rises against i_a > 0: v_a0 loses t_d V_dc, v_alpha 2/3 of it
    (0, 1, (30.0, -15.0, -15.0), (10.0, -5.0, -5.0), (-2.0 / 3.0, 0.0)),
    # the same rise with i_a < 0: the upper diode takes the current at once, nothing lost
    (0, 1, (-30.0, 15.0, 15.0), (-10.0, 5.0, 5.0), (0.0, 0.0)),
    # leg b falls against i_b < 0: v_b0 gains t_d V_dc, v_alpha -1/3, v_beta +1/sqrt(3)
    (3, 0, (10.0, -30.0, 20.0), (0.0, -10.0, 10.0), (-1.0 / 3.0, 1.0 / math.sqrt(3.0))),
    # no commutation, no blanking
    (1, 1, (30.0, -15.0, -15.0), (10.0, -5.0, -5.0), (0.0, 0.0)),
])
def test_dead_time_feedforward_adds_the_blanking_closed_form(old, new, i_front, i_rear,
                                                             per_commutation):
    """The estimator's dead-time compensation against the closed form of a blanked leg: the
    pole held by its diode for t_d loses or gains t_d V_dc, with the sign of the leg's
    current (both motors' summed), and both motors' flux estimates move by its alpha-beta
    share (1e-12: the same arithmetic)."""
    law = D.dtc(load_inverter_controller_params().dtc, TS)
    t_d = 2e-6
    law.params[D.P_DEAD] = t_d
    law.state[D.S_STARTED] = 1.0
    law.state[D.S_VECTOR] = old
    law.state[D.S_PSI:D.S_PSI + 4] = (0.9, 0.1, 0.8, -0.2)
    before = law.state[D.S_PSI:D.S_PSI + 4].copy()
    meas = np.zeros(N_MEAS)
    meas[MS_VDC] = 600.0
    meas[MS_MOTOR:MS_MOTOR + 3] = i_front
    meas[MS_MOTOR + 4:MS_MOTOR + 7] = i_rear
    D.dead_time_feedforward(law.state, law.params, meas, new)
    moved = law.state[D.S_PSI:D.S_PSI + 4] - before
    expected = t_d * 600.0 * np.array(per_commutation * 2)
    assert moved == pytest.approx(expected, abs=1e-12)


def test_dead_time_compensation_keeps_the_estimate_on_the_plants_flux(tmp_path):
    """The paper route's first 2 s on a plant with a 2 us dead time (ideal devices otherwise):
    the pure-integrator estimate, not knowing the blanking, is off the plant's flux by more
    than 0.1 Wb rms (observed 0.19: at a start the dead-time voltage is large against the
    back-EMF); with the compensation it stays within 0.005 Wb (observed 0.001: the estimator
    takes the same current sign the plant's blanking does, at the commutation)."""
    err = _estimator_error_without_and_with(
        tmp_path, ('plant.yaml', 'dead_time.plant.yaml'),
        'controllers_dead_time_compensation.yaml')
    assert err['off'] > 0.1 and err['on'] < 0.005, err


def test_sample_delay_acts_on_the_samples_of_the_call_before(law):
    """sample_delay_periods = 1: the first call acts on its own samples, every later one on
    those of the call before (the currents the estimator stores are those one call back), and
    the volt-seconds it integrates are those of the vector it chose two calls back, the one
    applied between the samples it now has and the ones before; without the delay, those of
    the vector of the last call (exact: the same function)."""
    from ev_common.switching import vector_index, vector_voltage
    for delay in (0, 1):
        lw = law.copy()
        lw.params[D.P_DELAY] = delay
        lw.params[D.P_T_REF:D.P_T_REF + 2] = (80.0, 80.0)
        out = np.zeros(3, dtype=np.int64)
        samples, chosen = [], []
        for k in range(8):
            meas = np.zeros(N_MEAS)
            meas[MS_VDC] = meas[MS_VDC_MEAN] = 600.0 + k
            meas[MS_MOTOR:MS_MOTOR + 3] = (10.0 + k, -5.0 - 0.5 * k, -5.0 - 0.5 * k)
            samples.append(meas.copy())
            lw.fn(lw.state, lw.params, lw.table, meas, out)
            chosen.append(vector_index(out[0], out[1], out[2]))
            seen = samples[max(k - delay, 0)]
            assert lw.state[D.S_I_PREV] == seen[MS_MOTOR], (delay, k)
            if k >= 2:
                applied = chosen[k - 1 - delay]
                v = vector_voltage(applied, seen[MS_VDC_MEAN])
                assert tuple(lw.state[D.S_V_PREV:D.S_V_PREV + 2]) == v, (delay, k)
        assert len(set(chosen)) > 1              # the law did switch

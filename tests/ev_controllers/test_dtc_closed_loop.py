"""Conventional DTC in closed loop with the switching-level plant (motor_only mechanics).

References: the flux band plus one period's flux step (closed form), the torque change one
switching period can make (closed form), and the speeds of the reference they follow."""
import math

import numpy as np
import pytest

from ev_controllers import dtc as D
from ev_controllers.inverter_controller import InverterController
from ev_controllers.params import load_inverter_controller_params
from ev_plant.plant import Plant, RoadInput

T_REF = 30.0


@pytest.fixture(scope='module')
def cparams():
    return load_inverter_controller_params()


def _run_torque_control(params, cparams, seconds):
    """Both inverters on DTC with fixed torque references; external wheel torques cancel the
    motor torque (a load machine), so the speed stays near its start."""
    plant = Plant(params)
    plant.set_speed(10.0)
    ts = params.sim.ts_s
    laws = [D.dtc(cparams.dtc, ts, master_mode=0) for _ in range(2)]
    for law in laws:
        law.params[D.P_T_REF:D.P_T_REF + 2] = T_REF
    road = RoadInput.flat(params.tyre, external_wheel_torque_n_m=(-T_REF,) * 4)
    chunks, est = [], []
    for _ in range(int(round(seconds / params.sim.tc_s))):
        chunks.append(plant.advance(laws[0], laws[1], road).array)
        est.append(laws[0].state.copy())
    return plant, np.concatenate(chunks), np.array(est)


@pytest.fixture(scope='module')
def torque_run(params, cparams):
    return _run_torque_control(params, cparams, 0.4)


def test_two_identical_motors_are_one_motor(torque_run):
    """Same voltage, load and initial state: front and rear trajectories coincide exactly, so
    a side behaves as one motor on its own inverter (what the next tests rely on)."""
    _plant, s, _est = torque_run
    from ev_plant.layout import SAMPLE_INDEX as I
    assert np.array_equal(s[:, I['torque_n_m_fl']], s[:, I['torque_n_m_rl']])
    assert np.array_equal(s[:, I['psi_s_alpha_wb_fl']], s[:, I['psi_s_alpha_wb_rl']])


def test_flux_locus_is_a_circle_in_the_band(torque_run, cparams, params):
    """After magnetisation (t > 0.1 s) the estimated |psi_s| stays within the band plus one
    period's flux step, |v| Ts = (2/3) V_dc Ts, and the plant's true flux traces a circle (all
    angles, radius within the estimate's bound plus the estimator error)."""
    _plant, s, est = torque_run
    from ev_plant.layout import SAMPLE_INDEX as I
    d = cparams.dtc
    tick0 = 100
    psi_est = est[tick0:, D.S_PSI_MAG]
    v_dc = s[:, I['v_dc_v']].max()
    step = 2.0 / 3.0 * v_dc * params.sim.ts_s
    assert np.all(np.abs(psi_est - d.flux_reference_wb) <= d.flux_band_wb + step)
    a = s[tick0 * 20:, I['psi_s_alpha_wb_fl']]
    b = s[tick0 * 20:, I['psi_s_beta_wb_fl']]
    r = np.hypot(a, b)
    angles = np.arctan2(b, a)
    assert np.ptp(angles) > 0.95 * 2 * math.pi
    # plus the estimator's error, bounded by the next test
    assert np.all(np.abs(r - d.flux_reference_wb) <= d.flux_band_wb + step + 1e-3)


def test_estimator_matches_the_plant_flux(torque_run):
    """The voltage model (volt-seconds from the period-mean bus voltage, trapezoidal R_s i)
    against the plant's own stator flux at the same instants: the law's estimate after a
    tick's last call and the plant's flux in that period's sample row. 1e-3 Wb is 0.1 % of
    the flux; the quadrature error of the trapezoid over 0.4 s is far below it."""
    _plant, s, est = torque_run
    from ev_plant.layout import SAMPLE_INDEX as I
    last = s.reshape(len(est), -1, s.shape[1])[:, -1, :]
    err_a = est[:, D.S_PSI] - last[:, I['psi_s_alpha_wb_fl']]
    err_b = est[:, D.S_PSI + 1] - last[:, I['psi_s_beta_wb_fl']]
    assert np.max(np.hypot(err_a, err_b)) < 1e-3


def test_torque_tracks_within_one_period_of_slew(torque_run, params):
    """The mean torque follows the reference, and no period's torque is further from it than
    the band plus the largest change one period can make: dT = 3/2 p |psi| |di|,
    |di| <= (|v| + |e|) Ts / (sigma L_s) with |v| = 2/3 V_dc. Prints the overshoot beyond the
    band that DTC at this Ts gives."""
    _plant, s, _est = torque_run
    from ev_plant.layout import SAMPLE_INDEX as I
    m = params.motor
    tq = s[2000:, I['torque_n_m_fl']]
    e_t = tq - T_REF
    v_dc = s[:, I['v_dc_v']].max()
    sigma_ls = m.l_s_h - m.l_m_h ** 2 / m.l_r_h
    omega_e = 2 * 30.0 + 20                   # electrical speed bound (rad/s), 2 pole pairs
    di = (2.0 / 3.0 * v_dc + omega_e * 1.0) * params.sim.ts_s / sigma_ls
    bound = 0.5 + 1.5 * m.pole_pairs * 1.0 * di
    print(f'torque ripple: rms {np.sqrt(np.mean(e_t ** 2)):.2f} N m, beyond the +/-0.5 band '
          f'by up to {np.max(np.abs(e_t)) - 0.5:.2f} N m (slew bound {bound:.1f} N m)')
    assert abs(np.mean(e_t)) < 0.1 * T_REF
    assert np.max(np.abs(e_t)) < bound


def test_master_regulated_slave_drifts_speeds_follow(params, cparams):
    """Left inverter, front wheel lightly and rear wheel heavily loaded by external torques,
    the side's speed loop on its mean wheel speed: the lower-torque motor (front) is master, its
    flux stays regulated while the slave's deviates more, and both speeds follow the reference.

    Two motors on one voltage share the stator frequency and (nearly) the flux, so at steady
    state their torque difference is carried by a slip difference: for small slip
    T = 3/2 p psi_r^2 w_slip / R_r with w_slip = p (w_s/p - w_m), hence
    w_front - w_rear = (T_rear - T_front) R_r / (3/2 p^2 psi_r^2), psi_r = psi_s L_m / L_r.
    The mean speed meets the reference (the PI integrates its error away); the wheels sit
    either side of it, apart by that closed-form slip difference.
    """
    plant = Plant(params)
    plant.set_speed(10.0)
    tc, ts = params.sim.tc_s, params.sim.ts_s
    ctl = [InverterController(cparams, s, tc, ts) for s in ('left', 'right')]
    omega_ref = 10.0 / params.vehicle.wheel_radius_m
    road = RoadInput.flat(params.tyre, external_wheel_torque_n_m=(-15.0, -15.0, -35.0, -15.0))
    masters, psi_f, psi_r, w, tq = [], [], [], [], []
    from ev_plant.layout import SAMPLE_INDEX as I
    for k in range(800):
        ws = plant.state[16:20]
        ctl[0].tick(omega_ref, ws[0], ws[2])
        ctl[1].tick(omega_ref, ws[1], ws[3])
        s = plant.advance(ctl[0].law, ctl[1].law, road).array
        if k >= 400:
            masters.append(ctl[0].law.state[D.S_MASTER])
            psi_f.append(s[:, I['psi_s_wb_fl']])
            psi_r.append(s[:, I['psi_s_wb_rl']])
            tq.append(s[:, [I['torque_n_m_fl'], I['torque_n_m_rl']]].mean(axis=0))
            w.append(plant.state[[16, 18]].copy())
    masters = np.array(masters)
    psi_f, psi_r = np.concatenate(psi_f), np.concatenate(psi_r)
    dev_f = np.sqrt(np.mean((psi_f - cparams.dtc.flux_reference_wb) ** 2))
    dev_r = np.sqrt(np.mean((psi_r - cparams.dtc.flux_reference_wb) ** 2))
    w_f, w_r = np.array(w).mean(axis=0)
    t_f, t_r = np.array(tq).mean(axis=0)
    m = params.motor
    psi_rotor = psi_f.mean() * m.l_m_h / m.l_r_h
    slip_diff = (t_r - t_f) * m.r_r_ohm / (1.5 * m.pole_pairs ** 2 * psi_rotor ** 2)
    print(f'front master {np.mean(masters == 0):.1%}; |psi| deviation rms front (master) '
          f'{dev_f:.4f} Wb, rear (slave) {dev_r:.4f} Wb; torques {t_f:.1f} / {t_r:.1f} N m; '
          f'speeds {w_f:.3f} / {w_r:.3f} rad/s (ref {omega_ref:.3f}); slip difference '
          f'{w_f - w_r:.3f} rad/s, closed form {slip_diff:.3f}')
    assert np.mean(masters == 0) > 0.95
    assert dev_r > 1.5 * dev_f
    assert dev_f < cparams.dtc.flux_band_wb + 0.05
    # the mean on the reference within 0.5 %; the slave below the master by the slip
    # difference, which matches the small-slip closed form within 30 % (the linear torque-slip
    # law and the rotor-flux estimate from |psi_s| are the approximations)
    assert abs(0.5 * (w_f + w_r) - omega_ref) < 0.005 * omega_ref
    assert w_f - w_r == pytest.approx(slip_diff, rel=0.3)
    assert w_f - w_r < 0.05 * omega_ref

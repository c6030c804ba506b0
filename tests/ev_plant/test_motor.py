"""Induction motor model against the steady-state T-equivalent circuit (closed form)."""
import math

import numpy as np
import pytest

from ev_plant import laws
from ev_plant.motor import pack_motor, sine_bench
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

F_HZ = 50.0
V_PEAK = 326.6  # 400 V line-to-line rms -> 230.9 V phase rms -> 326.6 V phase peak


def equivalent_circuit_torque(m, v_phase_rms, f_hz, slip):
    """T = 3 p |I_r'|^2 R_r / (s omega_s), per-phase T circuit with leakages L_ls, L_lr."""
    w = 2 * math.pi * f_hz
    l_ls, l_lr = m.l_s_h - m.l_m_h, m.l_r_h - m.l_m_h
    z_r = m.r_r_ohm / slip + 1j * w * l_lr
    z_m = 1j * w * m.l_m_h
    z_in = m.r_s_ohm + 1j * w * l_ls + z_m * z_r / (z_m + z_r)
    i_s = v_phase_rms / z_in
    i_r = i_s * z_m / (z_m + z_r)
    return 3 * m.pole_pairs * abs(i_r) ** 2 * m.r_r_ohm / (slip * w)


@pytest.mark.parametrize('slip', [-0.02, 0.005, 0.0274, 0.05, 0.2])
@pytest.mark.parametrize('motor_index', range(4))
def test_steady_torque_matches_equivalent_circuit(params, slip, motor_index):
    # Each of the four motors as the plant packs them, at fixed speed on a sinusoidal supply.
    mp = Plant(params)._mp[motor_index]
    omega_m = (1 - slip) * 2 * math.pi * F_HZ / params.motor.pole_pairs
    # 3 s is > 9 rotor time constants (L_r / R_r = 0.30 s): the start transient has decayed
    # below 1e-4 of the torque. Averaging over an integer number (5) of supply periods.
    t_mean, _ = sine_bench(mp, V_PEAK, F_HZ, omega_m, False, 3.0, 1e-5, 0.1)
    expected = equivalent_circuit_torque(params.motor, V_PEAK / math.sqrt(2), F_HZ, slip)
    # 1 %: the tolerance; the dynamic model and the circuit are the same physics, so
    # the residual is integration and transient error only (observed < 1e-5 relative).
    assert t_mean == pytest.approx(expected, rel=0.01)


def test_no_load_speed_is_synchronous_on_sine_supply(params):
    m = replace(params, motor={'friction_n_m_s_per_rad': 0.0}).motor
    _, omega = sine_bench(pack_motor(m, params.vehicle.wheel_radius_m), V_PEAK, F_HZ, 0.0, True,
                          3.0, 1e-5, 0.1)
    # Free acceleration with no load and no friction ends at synchronous speed omega_s / p;
    # 1e-4 relative allows for the residual of the last speed oscillation after 3 s.
    assert omega == pytest.approx(2 * math.pi * F_HZ / m.pole_pairs, rel=1e-4)


def test_no_load_speed_is_synchronous_through_inverters(params):
    # All four motors in the plant, fed by both inverters with open-loop V/f at 20 Hz, no road
    # load and no friction: every shaft settles at 2 pi 20 / p = 62.83 rad/s.
    p = replace(params, motor={'friction_n_m_s_per_rad': 0.0},
                vehicle={'rolling_resistance_coefficient': 0.0, 'drag_coefficient': 0.0})
    plant = Plant(p)
    law = laws.vf_sigma_delta(0.0, 20.0, 0.5, V_PEAK / 50.0, 10.0, p.sim.ts_s)
    plant.advance(law, law.copy(), RoadInput.flat(p.tyre), n_ticks=2000)
    # 2e-3: the sigma-delta modulator's volt-second error leaves a small ripple in torque and
    # a slowly decaying speed oscillation; 2 s after the ramp it is below 0.1 %.
    np.testing.assert_allclose(plant.wheel_speeds_rad_per_s(), 2 * math.pi * 20.0 / 2, rtol=2e-3)


def test_torque_definitions_agree(params):
    # T = 1.5 p psi_s x i_s equals -1.5 p psi_r x i_r (second form of the torque) at any state.
    from ev_plant.motor import currents
    rng = np.random.default_rng(7)
    mp = pack_motor(params.motor, params.vehicle.wheel_radius_m)
    for _ in range(20):
        psa, psb, pra, prb = rng.normal(size=4)
        isa, isb, ira, irb = currents(psa, psb, pra, prb, mp)
        t_s = 1.5 * 2 * (psa * isb - psb * isa)
        t_r = -1.5 * 2 * (pra * irb - prb * ira)
        assert t_s == pytest.approx(t_r, rel=1e-9, abs=1e-9)

"""Motor temperatures (ev_plant.motor_thermal, in the kernel): the network's constant-loss step
against its closed-form steady state and a second method for the transient, the resistances
against their temperature coefficients, and the coupling into the plant."""
import dataclasses

import numpy as np
import pytest
import scipy.linalg

from ev_common.config import ConfigError
from ev_plant import kernel, laws
from ev_plant.layout import (
    E_CU,
    E_CU_R,
    MP_RR,
    MP_RS,
    N_STATE,
    P_FE_M,
    PSI,
    TH_F,
    TH_R,
    TH_W,
)
from ev_plant.motor_thermal import network_matrices, pack_thermal, thermal_tick
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

P_S, P_R, P_FE = 900.0, 400.0, 250.0     # W: a hard-working motor's stator, rotor and iron loss


def _step(th, m, tc, n_ticks):
    """Run the kernel's thermal update for ``n_ticks`` ticks of ``tc`` with constant losses
    (the copper-loss integrals rising by P tc per tick), motor 0; returns the temperatures."""
    mp = np.zeros((4, 40))
    for row in mp:
        pack_thermal(row, m, th, tc)
    x = np.zeros(N_STATE)
    for slot in (TH_W, TH_R, TH_F):
        x[slot:slot + 4] = th.ambient_temperature_degc
    x[P_FE_M:P_FE_M + 4] = P_FE
    out = np.empty((n_ticks, 3))
    for k in range(n_ticks):
        x[E_CU:E_CU + 4] += (P_S + P_R) * tc
        x[E_CU_R:E_CU_R + 4] += P_R * tc
        thermal_tick(x, mp, tc)
        out[k] = x[TH_W], x[TH_R], x[TH_F]
    return out


def test_constant_loss_step_settles_at_the_closed_form(params):
    """Constant losses for 20 of the network's slowest time constants (at 1 s ticks; the update
    is exact for any tick length): the nodes settle where the network's resistances put
    them, T_f = T_a + R_fa (P_s + P_r + P_fe), T_w = T_f + R_wf P_s, T_r = T_f + R_rf P_r, to
    1e-6 K (e^-20 of a ~100 K rise is left: 2e-7 K)."""
    th = params.motor_thermal
    tau_slow = -1.0 / np.max(np.linalg.eigvals(network_matrices(th)[0]).real)
    t = _step(th, params.motor, 1.0, int(20 * tau_slow))
    t_f = th.ambient_temperature_degc + th.frame_to_ambient_k_per_w * (P_S + P_R + P_FE)
    expected = (t_f + th.winding_to_frame_k_per_w * P_S, t_f + th.rotor_to_frame_k_per_w * P_R,
                t_f)
    assert t[-1] == pytest.approx(expected, abs=1e-6)


def test_transient_equals_the_matrix_exponential(params):
    """The first 600 s at the rig's 1 ms tick against the ODE's solution by a second method,
    T(t) = T_ss + expm(A t) (T_0 - T_ss) with scipy's matrix exponential (Pade, not the
    eigen-decomposition the rig uses), every 10 s: within 1e-6 K (600 000 updates of a
    contraction: rounding only)."""
    th = params.motor_thermal
    tc = params.sim.tc_s
    n = int(round(600.0 / tc))
    t = _step(th, params.motor, tc, n)
    a, b = network_matrices(th)
    u = np.array([P_S, P_R, P_FE, th.ambient_temperature_degc])
    t_ss = -np.linalg.solve(a, b @ u)
    t0 = np.full(3, th.ambient_temperature_degc)
    for k in range(int(round(10.0 / tc)) - 1, n, int(round(10.0 / tc))):
        ref = t_ss + scipy.linalg.expm(a * (k + 1) * tc) @ (t0 - t_ss)
        assert t[k] == pytest.approx(ref, abs=1e-6), (k + 1) * tc
    assert t[-1, 0] - th.ambient_temperature_degc > 40.0      # it did heat


def test_resistances_follow_the_winding_and_cage_temperatures(params):
    """With resistance feedback, after each tick R_s = R_s,ref (1 + alpha_cu (T_w - T_ref)) and
    R_r = R_r,ref (1 + alpha_al (T_r - T_ref)) in the kernel's rows, at the temperatures the
    tick left (to 1e-12 relative); a motor started 100 K warm has 39 % more stator resistance,
    and the kernel's copper loss at a given state is 1.5 (R_s |i_s|^2 + R_r |i_r|^2) with the
    warm resistances, the currents from the fluxes by an independent inversion of the
    inductance matrix (1e-9: the same arithmetic in another order)."""
    th = dataclasses.replace(params.motor_thermal, resistance_feedback=True)
    p = replace(params, motor_thermal={'resistance_feedback': True})
    hot = Plant(p)
    cold = Plant(params)
    hot.state[TH_W:TH_W + 4] = th.reference_temperature_degc + 100.0
    hot.state[TH_R:TH_R + 4] = th.reference_temperature_degc + 100.0
    road = RoadInput.flat(p.tyre)
    for plant in (hot, cold):
        law = laws.vf_sigma_delta(0.0, 10.0, 0.1, laws.RATED_VOLTS_PER_HZ, 10.0, p.sim.ts_s)
        plant.advance(law, law.copy(), road, n_ticks=100)
    m = p.motor
    a = hot.arrays(road).motors
    for k in range(4):
        t_w, t_r = hot.state[TH_W + k], hot.state[TH_R + k]
        assert a[k, MP_RS] == pytest.approx(
            m.r_s_ohm * (1 + th.stator_temperature_coefficient_per_k
                         * (t_w - th.reference_temperature_degc)), rel=1e-12)
        assert a[k, MP_RR] == pytest.approx(
            m.r_r_ohm * (1 + th.rotor_temperature_coefficient_per_k
                         * (t_r - th.reference_temperature_degc)), rel=1e-12)
        assert a[k, MP_RS] > 1.38 * m.r_s_ohm
    assert cold.arrays(road).motors[0, MP_RS] == m.r_s_ohm       # no feedback: the preset's
    x = cold.state
    dx = np.zeros(N_STATE)
    kernel.derivative(x, hot.switch_state, a, hot.arrays(road).vehicle,
                      hot.arrays(road).soc_breakpoints, hot.arrays(road).ocv_v,
                      hot.arrays(road).road, 0, dx, np.zeros(kernel.N_WORK))
    l_inv = np.linalg.inv(np.array([[m.l_s_h, m.l_m_h], [m.l_m_h, m.l_r_h]]))
    i_s, i_r = l_inv @ np.array([x[PSI:PSI + 2], x[PSI + 2:PSI + 4]])
    expected = 1.5 * (a[0, MP_RS] * i_s @ i_s + a[0, MP_RR] * i_r @ i_r)
    assert dx[E_CU] == pytest.approx(expected, rel=1e-9)
    assert i_s @ i_s > 1.0              # there is current


def test_bad_thermal_parameters_are_named(params):
    with pytest.raises(ConfigError, match='frame_to_ambient_k_per_w: must be > 0'):
        replace(params, motor_thermal={'frame_to_ambient_k_per_w': 0.0})
    with pytest.raises(ConfigError, match='ambient_temperature_degc: must be a temperature'):
        replace(params, motor_thermal={'ambient_temperature_degc': float('nan')})
    with pytest.raises(ConfigError, match='resistance_feedback: must be true or false'):
        replace(params, motor_thermal={'resistance_feedback': 1})

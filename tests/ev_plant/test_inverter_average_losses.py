"""The plant's inverter losses at a sinusoidal operating point against the standard average-loss
expressions of a two-level inverter, evaluated with the same datasheet curves: a second method
(the duty-weighted integral over the fundamental) for what the kernel accumulates period by
period."""
import os

import numpy as np
import pytest

from ev_common.config import config_dir
from ev_plant import devices as D
from ev_plant import laws
from ev_plant.layout import E_INV_COND, E_INV_SW
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

F_HZ = 50.0
F_CARRIER_HZ = 10e3
M = 0.1


def average_losses(part, t_j, i_hat, phi, m, v_dc, f_c):
    """Per leg, sine-triangle PWM with pole duty d = (1 + m cos theta) / 2 and leg current
    i = I cos(theta - phi) (out of the leg):

        P_cond = 1/2pi int [d v_T(|i|) + (1 - d) v_D(|i|)] |i| (i > 0)
                        + [(1 - d) v_T(|i|) + d v_D(|i|)] |i| (i < 0) dtheta,
        P_sw = f_c 1/2pi int (E_on + E_rr + E_off)(|i|) dtheta V_dc / V_test

    (one diode-to-IGBT and one IGBT-to-diode commutation per carrier period), the closed
    forms of Bierhoff and Fuchs (IEEE PESC 2004) with the curves in place of threshold and
    slope, integrated on 20000 points."""
    theta = np.linspace(0.0, 2.0 * np.pi, 20000, endpoint=False)
    d = 0.5 * (1.0 + m * np.cos(theta))
    i = i_hat * np.cos(theta - phi)
    a = np.abs(i)
    v_t = D.drop_curve(part.igbt_channel, t_j, a)
    v_d = D.drop_curve(part.diode_channel, t_j, a)
    share_t = np.where(i > 0, d, 1.0 - d)
    p_cond = np.mean((share_t * v_t + (1.0 - share_t) * v_d) * a)
    e = (D.energy_curve(part.e_on, a) + D.energy_curve(part.e_rr, a)
         + D.energy_curve(part.e_off, a))
    p_sw = f_c * np.mean(e) * v_dc / part.e_on.v_test_v
    return p_cond, p_sw


def test_conduction_and_switching_loss_at_a_sinusoidal_point_equal_the_average_closed_form():
    """The left inverter, sine-triangle PWM (m = 0.1, 50 Hz, 10 kHz carrier resolved to the
    plant's 1 us periods), feeding its two motors with their rotors held (locked-rotor
    current, 90 A amplitude per leg): after 60 ms to settle, over two fundamental periods the
    kernel's conduction and switching energy per second against the average-loss expressions
    with the part's curves, at the fundamental's measured amplitude and phase and the mean bus
    voltage. Tolerance 1 % for both (observed 0.1 %): the carrier's current ripple rides on
    the fundamental, each commutation takes the ripple's current at its instant, and the duty
    is resolved to 1 % of the carrier period."""
    base = load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml')))
    p = replace(base, sim={'ts_s': 1e-6, 'h_s': 1e-6, 'mechanics': 'motor_only'},
                motor={'j_kg_m2': 1e6})
    plant = Plant(p)
    road = RoadInput.flat(p.tyre)
    pwm = laws.sine_triangle_pwm(M, F_HZ, F_CARRIER_HZ)
    off = laws.vector_sequence([0])
    plant.advance_periods(pwm, off, road, 60000)
    e0 = plant.state[[E_INV_COND, E_INV_SW]].copy()
    n = int(round(2.0 / F_HZ / p.sim.ts_s))
    s = plant.advance_periods(pwm, off, road, n)
    e1 = plant.state[[E_INV_COND, E_INV_SW]]
    span = n * p.sim.ts_s
    p_cond, p_sw = (e1 - e0) / span / 3.0            # per leg: the three legs are alike
    t = s['t_s']
    i_a = s['i_s_alpha_a_fl'] + s['i_s_alpha_a_rl']   # leg a carries both motors' phase a
    c = 2.0 * np.mean(i_a * np.exp(-1j * 2 * np.pi * F_HZ * t))
    i_hat, phi = abs(c), -np.angle(c)                 # i_a ~ I cos(w t - phi)
    assert 70.0 < i_hat < 120.0
    part = D.load_part(p.inverter.part)
    ref_cond, ref_sw = average_losses(part, p.inverter.junction_temperature_degc, i_hat, phi,
                                      M, float(np.mean(s['v_dc_v'])), F_CARRIER_HZ)
    assert p_cond == pytest.approx(ref_cond, rel=0.01), (p_cond, ref_cond)
    assert p_sw == pytest.approx(ref_sw, rel=0.01), (p_sw, ref_sw)

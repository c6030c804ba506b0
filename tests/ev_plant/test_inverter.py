"""Two-level inverter: the vector table and the DC-side power balance."""
import math

import numpy as np
import pytest

from ev_plant import laws
from ev_plant.inverter import VECTOR_SWITCHES, alpha_beta_voltage, dc_current, vector_index
from ev_plant.layout import SM_I_ALPHA, SM_I_BETA, SM_I_DC, SM_VDC, SM_VECTOR
from ev_plant.plant import Plant, RoadInput

# Phase-to-neutral voltages of an isolated-star load, in units of V_dc, written out by hand
# from the textbook table (e.g. Mohan, Power Electronics, space-vector section).
PHASE_VOLTAGES = {
    (0, 0, 0): (0, 0, 0), (1, 1, 1): (0, 0, 0),
    (1, 0, 0): (2 / 3, -1 / 3, -1 / 3), (1, 1, 0): (1 / 3, 1 / 3, -2 / 3),
    (0, 1, 0): (-1 / 3, 2 / 3, -1 / 3), (0, 1, 1): (-2 / 3, 1 / 3, 1 / 3),
    (0, 0, 1): (-1 / 3, -1 / 3, 2 / 3), (1, 0, 1): (1 / 3, -2 / 3, 1 / 3),
}
# Takahashi numbering: V1..V6 at 0, 60, ..., 300 degrees; V0 and V7 zero.
VECTOR_ANGLE_DEG = {1: 0, 2: 60, 3: 120, 4: 180, 5: 240, 6: 300}


@pytest.mark.parametrize('index', range(8))
def test_vector_voltages_match_table(index):
    v_dc = 600.0
    sa, sb, sc = (int(s) for s in VECTOR_SWITCHES[index])
    va, vb, vc = (v_dc * u for u in PHASE_VOLTAGES[(sa, sb, sc)])
    alpha, beta = alpha_beta_voltage(sa, sb, sc, v_dc)
    # amplitude-invariant Clarke of the tabulated phase voltages
    assert alpha == pytest.approx(2 / 3 * (va - 0.5 * vb - 0.5 * vc), abs=1e-9)
    assert beta == pytest.approx((vb - vc) / math.sqrt(3), abs=1e-9)
    assert vector_index(sa, sb, sc) == index
    if index in VECTOR_ANGLE_DEG:
        assert math.hypot(alpha, beta) == pytest.approx(2 / 3 * v_dc, rel=1e-12)
        assert math.degrees(math.atan2(beta, alpha)) % 360 == pytest.approx(
            VECTOR_ANGLE_DEG[index], abs=1e-9)


def test_dc_current_equals_phase_current_sum():
    rng = np.random.default_rng(3)
    for _ in range(50):
        ia1, ib1, ia2, ib2 = rng.normal(scale=50, size=4)
        sa, sb, sc = rng.integers(0, 2, size=3)
        # phase currents from alpha-beta (amplitude invariant), written out
        a1, b1 = ia1, -0.5 * ia1 + math.sqrt(3) / 2 * ib1
        c1 = -a1 - b1
        a2, b2 = ia2, -0.5 * ia2 + math.sqrt(3) / 2 * ib2
        c2 = -a2 - b2
        expected = sa * (a1 + a2) + sb * (b1 + b2) + sc * (c1 + c2)
        assert dc_current(sa, sb, sc, ia1, ib1, ia2, ib2) == pytest.approx(expected, abs=1e-9)


def test_dc_power_equals_motor_input_power_at_every_sample(params):
    plant = Plant(params)
    law = laws.vf_sigma_delta(0.0, 20.0, 0.2, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V,
                              params.sim.ts_s)
    s = plant.advance(law, laws.six_step(15.0), RoadInput.flat(params.tyre), n_ticks=200).array
    v_dc = s[:, SM_VDC]
    for inv, motors in ((0, (0, 2)), (1, (1, 3))):
        switches = VECTOR_SWITCHES[s[:, SM_VECTOR + inv].astype(int)]
        p_dc = v_dc * s[:, SM_I_DC + inv]
        p_motors = np.zeros_like(p_dc)
        for m in motors:
            # v_alpha, v_beta of the applied vector, from its switch states (independent form)
            va = v_dc * (2 * switches[:, 0] - switches[:, 1] - switches[:, 2]) / 3
            vb = v_dc * (switches[:, 1] - switches[:, 2]) / math.sqrt(3)
            p_motors += 1.5 * (va * s[:, SM_I_ALPHA + m] + vb * s[:, SM_I_BETA + m])
        assert np.count_nonzero(p_dc) > 100  # the run is not all zero vectors
        # "to rounding": 1e-9 of the largest power in the run
        np.testing.assert_allclose(p_dc, p_motors, rtol=0, atol=1e-9 * np.max(np.abs(p_motors)))

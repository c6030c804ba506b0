"""The kernel's contract: batching, the law interface and its errors."""
import math

import numpy as np
import pytest

from ev_common.jit import jit
from ev_common.switching import LawError, SwitchingLaw
from ev_plant import laws
from ev_plant.layout import AY_FILT, DISTANCE, MS_MOTOR, MS_T, MS_VDC, SM_VECTOR, VX
from ev_plant.plant import Plant, PlantError, RoadInput


def test_one_call_of_n_ticks_equals_n_calls_of_one_tick(params):
    # What lets a node advance the plant one tick per message: batching changes nothing.
    road = RoadInput.flat(params.tyre)
    a, b = Plant(params), Plant(params)
    la, lb = (laws.vf_sigma_delta(0.0, 10.0, 0.1, 6.5, 10.0, params.sim.ts_s) for _ in range(2))
    la_r, lb_r = la.copy(), lb.copy()
    sa = a.advance(la, la_r, road, n_ticks=50).array
    sb = np.concatenate([b.advance(lb, lb_r, road).array for _ in range(50)])
    assert np.array_equal(sa, sb) and np.array_equal(a.state, b.state)


def test_six_step_applies_each_vector_for_a_sixth_of_the_period(params):
    plant = Plant(params)
    f_hz = 10.0  # 0.1 s period = 2000 switching periods
    s = plant.advance(laws.six_step(f_hz), laws.vector_sequence([0]), RoadInput.flat(params.tyre),
                      n_ticks=100)
    vec = s.array[:, SM_VECTOR].astype(int)
    counts = np.bincount(vec, minlength=8)
    assert counts[0] == 0 and counts[7] == 0
    # each active vector covers 1/6 of the period within one switching period
    assert np.all(np.abs(counts[1:7] - 2000 / 6) <= 1)
    assert np.all(s.array[:, SM_VECTOR + 1] == 0)


@jit
def _broken_law(state, params, table, meas, out):
    out[0] = 2
    out[1] = 0
    out[2] = 0


@jit
def _echo_law(state, params, table, meas, out):
    # records what it was shown: time, bus voltage and the phase-current sum of both motors
    state[0] = meas[MS_T]
    state[1] = meas[MS_VDC]
    state[2] = max(state[2], abs(meas[MS_MOTOR] + meas[MS_MOTOR + 1] + meas[MS_MOTOR + 2]))
    out[0] = 1
    out[1] = 0
    out[2] = 0


def test_law_that_writes_an_invalid_switch_state_is_rejected(params):
    plant = Plant(params)
    with pytest.raises(ValueError, match='switch state other than 0 or 1'):
        plant.advance(SwitchingLaw(_broken_law, np.zeros(1), np.zeros(1)),
                      laws.vector_sequence([0]), RoadInput.flat(params.tyre))


def test_law_sees_period_start_time_and_measurements(params):
    plant = Plant(params)
    echo = SwitchingLaw(_echo_law, np.zeros(1), np.zeros(3))
    plant.advance(echo, laws.vector_sequence([0]), RoadInput.flat(params.tyre), n_ticks=3)
    n = 3 * params.sim.periods_per_tick
    assert echo.state[0] == (n - 1) * params.sim.ts_s  # exactly: time is index * ts
    assert 0.8 * params.battery.ocv_v[0] < echo.state[1] < params.battery.ocv_v[-1]
    assert echo.state[2] < 1e-9  # measured phase currents sum to zero (isolated star)


def test_nan_in_road_input_or_law_params_is_named(params):
    plant = Plant(params)
    with pytest.raises(PlantError, match='road input contains NaN'):
        plant.advance(laws.six_step(5.0), laws.six_step(5.0),
                      RoadInput.flat(params.tyre, grade_rad=math.nan))
    with pytest.raises(LawError, match='six_step_law: parameters contain NaN'):
        laws.six_step(math.nan)
    with pytest.raises(ValueError, match='vector numbers must be 0..7'):
        laws.vector_sequence([8])


def test_motor_only_leaves_every_body_state_untouched(params):
    # In motor_only the body (VX .. AY_FILT but the distance) has no dynamics: after a driven
    # run those slots are still exactly zero (a slot left out of the derivative would integrate
    # stale memory).
    plant = Plant(params)
    law = laws.vf_sigma_delta(0.0, 10.0, 0.1, 6.5, 10.0, params.sim.ts_s)
    plant.advance(law, law.copy(), RoadInput.flat(params.tyre, steering_angle_rad=0.1), 100)
    body = [i for i in range(VX, AY_FILT + 1) if i != DISTANCE]
    assert np.all(plant.state[body] == 0.0)
    assert plant.distance_m() > 0.0


def test_period_mean_bus_voltage_is_the_time_average(params):
    """meas[MS_VDC_MEAN] (state V_DC_MEAN) against a second method: the same period integrated
    with 200 small RK4 steps, v_dc sampled at every step and averaged by the trapezoid rule.
    Tolerance 1e-6 relative: v_dc is linear in the currents, which RK4 resolves to ~1e-9."""
    from ev_plant import kernel
    from ev_plant.layout import N_STATE, V_DC_MEAN
    p1 = params.with_sim(tc_s=params.sim.ts_s)            # one switching period per tick
    plant = Plant(p1)
    road = RoadInput.flat(params.tyre)
    left, right = laws.six_step(20.0), laws.six_step(20.0, 1.0)
    plant.advance(left, right, road, n_ticks=1234)        # currents flowing, vectors changing
    x = plant.state.copy()
    plant.advance(left, right, road)
    sw = plant.switch_state.copy()                        # the vectors of that period
    n = 200
    h = params.sim.ts_s / n
    k = np.zeros((5, N_STATE))
    wk = np.zeros(kernel.N_WORK)
    v = []
    for i in range(n + 1):
        v.append(kernel.electrical_outputs(x, sw, plant._mp, plant._vp, plant._soc_bp,
                                           plant._ocv, wk)[2])
        if i < n:
            kernel.rk4_step(x, sw, plant._mp, plant._vp, plant._soc_bp, plant._ocv, road.packed,
                            0, h, k, wk)
    v_mean = (sum(v) - 0.5 * (v[0] + v[-1])) / n
    assert plant.state[V_DC_MEAN] == pytest.approx(v_mean, rel=1e-6)
    assert abs(v[-1] - v[0]) > 0.1      # the bus does move within the period

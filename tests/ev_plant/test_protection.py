"""The inverters' protection (ev_plant.protection, ev_plant.inverter.open_inverter): an
overcurrent trip where the closed-form current crosses its threshold, the diodes' freewheeling
decay after a trip against the machine's closed form, the energy balance through a trip, the
DC-link and junction protections, what the law sees, and the validation."""
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_plant import laws
from ev_plant.layout import (
    GATES_OFF,
    MS_TRIP,
    N_COMM,
    PSI,
    TRIP_OVERCURRENT,
    V_C,
    VP_PROT_BAND,
)
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

SQRT3 = np.sqrt(3.0)


def _stiff_bus(params, overcurrent_a, **sections):
    """A plant whose DC link holds the battery's voltage (R_b C = 1 ms, R_b I ~ 0.2 V at
    200 A: the closed forms below take V_dc constant) with an overcurrent threshold."""
    return Plant(replace(params, battery={'r_internal_ohm': 1.0e-3,
                                          'dc_link_capacitance_f': 1.0},
                         protection={'overcurrent_a': overcurrent_a}, **sections))


def _standstill_axis(m, v_u, z0, t):
    """(i_s, i_r) (A) along a fixed axis u of a machine at standstill from fluxes z0 =
    (psi_s, psi_r) (Wb) along it, with the constant stator voltage v_u (V) along it:
    dz/dt = A z + b, A = -diag(R_s, R_r) L^-1, b = (v_u, 0), so
    z(t) = e^(A t) (z0 + A^-1 b) - A^-1 b, e^(A t) by the eigenvectors of the 2 x 2 A (a
    second-order linear circuit; no torque, so the rotor stays at rest)."""
    ell = np.array([[m.l_s_h, m.l_m_h], [m.l_m_h, m.l_r_h]])
    a = -np.diag([m.r_s_ohm, m.r_r_ohm]) @ np.linalg.inv(ell)
    b = np.array([v_u, 0.0])
    lam, vec = np.linalg.eig(a)
    shift = np.linalg.solve(a, b)
    c = np.linalg.solve(vec, np.asarray(z0) + shift)
    z = (vec * c) @ np.exp(np.outer(lam, np.atleast_1d(t))) - shift[:, None]
    return np.linalg.solve(ell, z)


def _excite_left(plant, i0_a):
    """Both left motors (fl, rl) at rest carrying the DC current i_a = i0, i_b = -i0, i_c = 0
    in steady state (i_r = 0: psi_s = L_s i_s, psi_r = L_m i_s), the right ones dead. The
    current lies along u = (sqrt(3)/2, -1/2) with |i_s| = 2 i0 / sqrt(3)."""
    m = plant.params.motor
    i_al, i_be = i0_a, -i0_a / SQRT3
    for k in (0, 2):
        b = PSI + 4 * k
        plant.state[b:b + 4] = (m.l_s_h * i_al, m.l_s_h * i_be, m.l_m_h * i_al, m.l_m_h * i_be)


def test_freewheeling_decay_equals_the_closed_form(params):
    """After a trip the two conducting legs' diodes put the full bus across the machine against
    its current: with i_a = i0 > 0 through the lower diode (pole 0) and i_b = -i0 through the
    upper one (pole V_dc), i_c = 0 in the band (pole V_dc / 2), v_s = V_dc (-1/2, 1/(2 sqrt 3))
    = -(V_dc / sqrt 3) u. The left motors at rest then follow the standstill circuit along u
    (:func:`_standstill_axis`) until the current dies out, and after it stays within the
    diodes' band. Tolerances: 1e-4 of i0 on the decay (RK4 at 5 us on time constants of a
    few ms is far more exact; the bus moves ~0.2 V of 682 V), one sample (50 us) on the time
    it dies out."""
    i0 = 100.0
    plant = _stiff_bus(params, overcurrent_a=150.0)
    _excite_left(plant, i0)
    off = laws.fixed_switches()
    road = RoadInput.flat(params.tyre)
    m = params.motor
    ts = params.sim.ts_s
    v_dc = plant.state[V_C]
    # period 1: V0 applied (v = 0) until the check at its end sees 2 i0 > 150 A on leg a
    s = plant.advance_periods(off, off.copy(), road, 1)
    (trip,) = plant.trips()
    assert (trip.inverter, trip.protection, trip.leg) == ('left', 'overcurrent', 'a')
    assert trip.time_s == pytest.approx(ts, abs=1e-12)
    i_s0 = 2.0 * i0 / SQRT3
    z0 = (m.l_s_h * i_s0, m.l_m_h * i_s0)
    i_trip = _standstill_axis(m, 0.0, z0, ts)[:, 0]
    assert trip.value == pytest.approx(SQRT3 * i_trip[0], rel=1e-6)   # leg a: 2 i_a
    z_trip = np.array([[m.l_s_h, m.l_m_h], [m.l_m_h, m.l_r_h]]) @ i_trip
    n = 60
    s = plant.advance_periods(off, off.copy(), road, n)
    t = np.arange(n) * ts
    u = np.array([SQRT3 / 2.0, -0.5])
    i_u = s['i_s_alpha_a_fl'] * u[0] + s['i_s_beta_a_fl'] * u[1]
    ref = _standstill_axis(m, -v_dc / SQRT3, z_trip, t)[0]
    band = plant.arrays(road).vehicle[VP_PROT_BAND] * v_dc
    conducting = SQRT3 * ref > band
    assert conducting.sum() >= 5, 'the decay must span several samples'
    np.testing.assert_allclose(i_u[conducting], ref[conducting], atol=1e-4 * i0)
    t_out = np.interp(0.0, -ref, t)           # the closed form's current reaches 0
    t_kernel = t[np.argmax(SQRT3 * i_u < band)]
    assert abs(t_kernel - t_out) <= ts
    # the diodes block from then on: the leg currents stay within the band for 20 ms
    s = plant.advance_periods(off, off.copy(), road, 400)
    legs = 2.0 * np.abs(s['i_s_alpha_a_fl'])
    assert legs.max() < band


def test_overcurrent_trips_where_the_closed_form_current_crosses(params):
    """V1 held on the left motors at rest: i_alpha rises as the standstill circuit along alpha
    says (v_alpha = 2/3 V_dc), leg a carries 2 i_alpha (both motors). The trip comes at the end
    of the first substep at which the closed-form leg current passes 300 A, with that current
    to 2e-4 (RK4 at 50 us on ms time constants is exact to ~1e-8; the bus sags by up to
    R_b i = 0.3 V, 4e-4 of V_dc, at the trip, and the current by its mean over the rise), and
    from then on the law's vector is ignored: the switches stay open and the legs commutate
    no more."""
    plant = _stiff_bus(params, overcurrent_a=300.0)
    m = params.motor
    ts = params.sim.ts_s
    v1 = laws.fixed_switches()
    v1.params[:3] = (1, 0, 0)
    off = laws.fixed_switches()
    v_dc = plant.state[V_C]
    plant.advance_periods(v1, off, RoadInput.flat(params.tyre), 100)
    t = np.arange(1, 101) * ts
    leg = 2.0 * _standstill_axis(m, 2.0 / 3.0 * v_dc, (0.0, 0.0), t)[0]
    first = int(np.argmax(leg > 300.0))
    assert 0 < first < 99
    (trip,) = plant.trips()
    assert (trip.inverter, trip.protection, trip.leg) == ('left', 'overcurrent', 'a')
    assert trip.time_s == pytest.approx(t[first], abs=1e-12)
    assert trip.value == pytest.approx(leg[first], rel=2e-4)
    assert plant.state[GATES_OFF] == 1.0 and plant.state[GATES_OFF + 1] == 0.0
    assert np.all(plant.switch_state[:3] == 0)
    comm = plant.state[N_COMM:N_COMM + 3].copy()
    plant.advance_periods(v1, off, RoadInput.flat(params.tyre), 20)
    np.testing.assert_array_equal(plant.state[N_COMM:N_COMM + 3], comm)
    meas_l, meas_r = plant.measure()
    assert meas_l[MS_TRIP] == TRIP_OVERCURRENT and meas_r[MS_TRIP] == 0.0


def test_energy_balance_closes_through_a_trip():
    """A V/f start with the datasheet part's losses that trips on overcurrent (80 A per leg)
    while accelerating and freewheels on: battery = losses + stored energy, to the residual
    of the same start without protection (RK4's, ~1e-6 of the terminal energy; 1e-5 allows
    the tripped periods' finer steps). The diodes' conduction is in the inverter's loss and
    their band returns its energy to the DC link."""
    lossy = load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml')))
    residual = {}
    for oc in (0.0, 80.0):
        p = replace(lossy, protection={'overcurrent_a': oc})
        plant = Plant(p)
        x0 = plant.state.copy()
        up = laws.vf_sigma_delta(0.0, 20.0, 0.3, laws.RATED_VOLTS_PER_HZ, 10.0, p.sim.ts_s)
        plant.advance(up, up.copy(), RoadInput.flat(p.tyre), n_ticks=300)
        led = plant.energy_ledger(since=x0)
        residual[oc] = led.residual_j / led.terminal_out_j
        if oc:
            assert [e.protection for e in plant.trips()] == ['overcurrent'] * 2
            assert led.inverter_conduction_j > 0.0
    assert abs(residual[0.0]) < 1e-5
    assert abs(residual[80.0]) < 1e-5


def test_dc_overvoltage_trips_both_inverters(params):
    """A threshold below the bus's voltage at rest: both inverters trip at the first check,
    with the bus's voltage as the value and no leg."""
    p = replace(params, protection={'dc_overvoltage_v': 600.0})
    plant = Plant(p)
    v = plant.state[V_C]
    off = laws.fixed_switches()
    plant.advance_periods(off, off.copy(), RoadInput.flat(p.tyre), 2)
    trips = plant.trips()
    assert [(e.inverter, e.protection, e.leg) for e in trips] == [
        ('left', 'dc_overvoltage', ''), ('right', 'dc_overvoltage', '')]
    assert all(e.value == pytest.approx(v, rel=1e-9) for e in trips)
    assert all(e.time_s == pytest.approx(p.sim.ts_s, abs=1e-12) for e in trips)


def test_junction_overtemperature_trips_per_tick():
    """Coupled junctions start at the 65 C coolant; a 60 C limit trips each inverter at the
    first tick's thermal update (t = Tc), on its hottest device's leg, with its temperature."""
    p = load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml',
                                        'junction_temperature.plant.yaml')))
    p = replace(p, protection={'junction_limit_degc': 60.0})
    plant = Plant(p)
    off = laws.fixed_switches()
    plant.advance(off, off.copy(), RoadInput.flat(p.tyre), n_ticks=2)
    trips = plant.trips()
    assert [(e.inverter, e.protection) for e in trips] == [
        ('left', 'junction_overtemperature'), ('right', 'junction_overtemperature')]
    assert all(e.time_s == pytest.approx(p.sim.tc_s, abs=1e-12) for e in trips)
    assert all(e.value > 60.0 and e.leg in 'abc' for e in trips)


def test_no_trip_without_protection(params):
    """The default plant: every threshold off, a V1 start draws ~800 A per leg untripped."""
    plant = Plant(params)
    v1 = laws.fixed_switches()
    v1.params[:3] = (1, 0, 0)
    off = laws.fixed_switches()
    plant.advance_periods(v1, off, RoadInput.flat(params.tyre), 100)
    assert plant.trips() == ()


def test_bad_protection_is_named(params):
    with pytest.raises(ConfigError, match='protection.overcurrent_a: must not exceed the '
                                          "module's repetitive peak current"):
        replace(params, protection={'overcurrent_a': 401.0})
    with pytest.raises(ConfigError, match='protection.junction_limit_degc: the junction '
                                          'over-temperature protection needs'):
        replace(params, protection={'junction_limit_degc': 150.0})
    with pytest.raises(ConfigError, match='on_trip: must be one of'):
        replace(params, protection={'on_trip': 'halt'})
    with pytest.raises(ConfigError, match='dc_overvoltage_v: must be >= 0'):
        replace(params, protection={'dc_overvoltage_v': float('nan')})
    with pytest.raises(ConfigError, match='substeps_when_tripped: must be an integer'):
        replace(params, protection={'substeps_when_tripped': 0})

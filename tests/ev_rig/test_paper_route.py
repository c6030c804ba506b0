"""The paper's route in closed loop, measured from the bags: distance, speed response against
the torque-limited closed form, energy balance from the recorded state, vehicle mode."""
import numpy as np
import pytest

from ev_common.topics import WHEEL_NAMES


def test_motor_only_distance_is_290_m(paper_motor_only):
    """Paper section 4: 290 m in 20 s. Tolerance 2 % (the issue's): the reference itself gives
    290.3 m (tests/ev_driver), the follower lags by a few tenths of a metre per step."""
    result, metrics, _data = paper_motor_only
    assert not result.interrupted and result.ticks == 20000
    assert metrics.distance_m == pytest.approx(290.0, rel=0.02)


def test_steady_state_error_is_small(paper_motor_only):
    """The PI's integral removes the steady error; what remains is the speed ripple of the
    torque ripple on the rotor inertia. 0.1 % is ten times the measured figure and matches
    the order of the paper's Table 3 (0.07 %)."""
    _r, metrics, _d = paper_motor_only
    for m in metrics.motors:
        assert m.steady_state_error_percent < 0.1, m.wheel


def test_rise_time_is_the_torque_limited_closed_form(paper_motor_only):
    """A reference step of d_omega with the torque at its limit: J_eq d_omega/dt =
    +/-T_max - T_load, so 10 % -> 90 % takes 0.8 |d_omega| J_eq / (T_max -/+ T_load), with
    T_load the torque the motor held before the step and J_eq = J_w + G^2 J_m (from the bag's
    parameters). Tolerance 15 %: the torque is at the limit only on average (DTC ripple) and
    leaves it in the last part of the rise."""
    _r, metrics, data = paper_motor_only
    veh = data.metadata['rig.plant']['vehicle']
    j_eq = veh['wheel_inertia_kg_m2'] + veh['gear_ratio'] ** 2 * \
        data.metadata['rig.plant']['motor']['j_kg_m2']
    t_max = metrics.torque_limit_n_m
    checked = 0
    for i, m in enumerate(metrics.motors):
        for s in m.steps:
            d_omega = s.to_rad_per_s - s.from_rad_per_s
            # the 70 <-> 50 km/h steps (4, 9.5, 12 s); at 17.5 and 19 s the grade changes with
            # the speed, so the load is not the one held before the step
            if abs(d_omega) < 15.0:
                continue
            k = int(round(s.t_step_s / 1e-3))
            t_load = float(np.mean(data.torque_ref[k - 200:k, i]))
            expected = 0.8 * abs(d_omega) * j_eq / (t_max - np.sign(d_omega) * t_load)
            assert s.rise_time_s == pytest.approx(expected, rel=0.15), (m.wheel, s.t_step_s)
            checked += 1
    assert checked == 4 * 3


def test_energy_balance_from_the_bag(paper_motor_only):
    """chemical = battery loss + copper + friction + road + grade + tyre + brakes +
    delta(magnetic + kinetic + DC link) - external, from the /plant/state channels alone. The
    plant integrates all of them with one RK4 (docs/plant.md); 1e-4 of the energy throughput
    bounds its error."""
    _r, _m, data = paper_motor_only
    st = {k: v[-1] - v[0] for k, v in data.state.items()}
    out = (st['battery_loss_j'] + st['copper_loss_j'] + st['friction_loss_j'] + st['road_work_j']
           + st['grade_work_j'] + st['tyre_loss_j'] + st['brake_loss_j']
           + st['magnetic_energy_j'] + st['kinetic_energy_j'] + st['dc_link_energy_j']
           - st['external_work_j'])
    assert st['chemical_energy_j'] == pytest.approx(out, rel=1e-4)


def test_ed_references_in_the_bag(paper_motor_only):
    """In the right turn (4 - 9.5 s) the right side's reference is lower, in the left turn the
    left side's; on the straights they are equal."""
    _r, _m, d = paper_motor_only
    t = d.t_cmd
    fl, fr = WHEEL_NAMES.index('fl'), WHEEL_NAMES.index('fr')
    right = (t > 5) & (t < 9)
    left = (t > 13) & (t < 17)
    straight = (t > 10) & (t < 11.9)
    assert np.all(d.wheel_ref[right, fr] < d.wheel_ref[right, fl])
    assert np.all(d.wheel_ref[left, fl] < d.wheel_ref[left, fr])
    assert np.array_equal(d.wheel_ref[straight, fl], d.wheel_ref[straight, fr])


def test_vehicle_mode_follows_within_its_torque(paper_vehicle):
    """Vehicle mode (controllers_vehicle.yaml: 250 N m per motor): four motors move 1540 kg at
    ~2 m/s2, so the car cannot follow the paper's 2 s start to 70 km/h (9.7 m/s2). The run
    completes, and every excursion of the vehicle speed beyond +/-2 km/h overlaps a stretch
    where a motor's torque reference is at its limit."""
    result, metrics, _data = paper_vehicle
    assert not result.interrupted and result.ticks == 20000
    assert metrics.vehicle_speed_excursions, 'the 2 s start to 70 km/h must saturate'
    sat = [iv for m in metrics.motors for iv in m.saturation_intervals_s]
    for a, b, _err in metrics.vehicle_speed_excursions:
        assert any(sa < b and sb > a for sa, sb in sat), (a, b)
    excursions = [(round(a, 2), round(b, 2), round(e, 1))
                  for a, b, e in metrics.vehicle_speed_excursions]
    print(f'vehicle mode: distance {metrics.distance_m:.1f} m, excursions {excursions}')

"""Mechanics against closed forms: coast-down, grade hold, steady turn, loads, tyre curve.

The motors stay unexcited (zero flux, zero vector held by Plant.hold_vector): they add only
their inertia, and their viscous friction where a test keeps it.
"""
import math

import numpy as np
import pytest

from ev_plant.layout import AX_FILT, AY_FILT, OMEGA_W, VX, VY, YAW_RATE
from ev_plant.mechanics import magic_formula
from ev_plant.params import GRAVITY_M_PER_S2 as G
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace


def vehicle_plant(params, **vehicle_changes) -> Plant:
    p = replace(params, sim={'mechanics': 'vehicle'}, motor={'friction_n_m_s_per_rad': 0.0},
                vehicle=vehicle_changes)
    return Plant(p)


def effective_mass(p) -> float:
    """M + 4 J_eq / R^2: the rotating wheels and rotors as translational mass."""
    v = p.vehicle
    j_eq = v.wheel_inertia_kg_m2 + v.gear_ratio ** 2 * p.motor.j_kg_m2
    return v.mass_kg + 4 * j_eq / v.wheel_radius_m ** 2


def test_coast_down_aero_only(params):
    plant = vehicle_plant(params, rolling_resistance_coefficient=0.0)
    p = plant.params
    v0, t = 30.0, 30.0
    plant.set_speed(v0)
    plant.hold_vector(RoadInput.flat(p.tyre), t)
    # m_eff dv/dt = -k v^2  ->  v(t) = v0 / (1 + k v0 t / m_eff),  k = rho A Cd / 2
    k = 0.5 * p.vehicle.air_density_kg_per_m3 * p.vehicle.frontal_area_m2 \
        * p.vehicle.drag_coefficient
    expected = v0 / (1 + k * v0 * t / effective_mass(p))
    # 0.2 %: the closed form ignores the tyre slip that transmits the wheels' inertia force
    # (slip ~ 1e-4 here) and the lag of the load transfer.
    assert plant.state[VX] == pytest.approx(expected, rel=2e-3)
    assert plant.state[VX] < 0.8 * v0  # the test is not trivially satisfied


def test_coast_down_rolling_only(params):
    plant = vehicle_plant(params, drag_coefficient=0.0)
    p = plant.params
    v0, t = 10.0, 8.0
    plant.set_speed(v0)
    plant.hold_vector(RoadInput.flat(p.tyre), t)
    # constant deceleration Crr M g / m_eff while v >> v_roll (here v > 2 m/s >> 0.05 m/s)
    expected = v0 - p.vehicle.rolling_resistance_coefficient * p.vehicle.mass_kg * G * t \
        / effective_mass(p)
    assert expected > 2.0
    assert plant.state[VX] == pytest.approx(expected, rel=2e-3)


def test_coast_down_to_rest_stays_at_rest(params):
    plant = vehicle_plant(params, drag_coefficient=0.0)
    plant.set_speed(1.0)
    plant.hold_vector(RoadInput.flat(plant.params.tyre), 20.0)
    # after stopping (at ~ 1.1 s) the car does not creep or oscillate: within 1 mm/s of rest
    assert abs(plant.state[VX]) < 1e-3
    assert np.all(np.abs(plant.state[OMEGA_W:OMEGA_W + 4]) < 1e-2)


@pytest.mark.parametrize('mechanics', ['motor_only', 'vehicle'])
def test_car_at_rest_with_zero_torque_stays_at_rest(params, mechanics):
    plant = Plant(replace(params, sim={'mechanics': mechanics}))
    plant.hold_vector(RoadInput.flat(plant.params.tyre), 2.0)
    assert np.all(plant.state[OMEGA_W:OMEGA_W + 4] == 0.0)
    assert plant.state[VX] == 0.0 and plant.state[VY] == 0.0


def test_torque_that_holds_the_car_on_a_10_percent_grade(params):
    grade = math.atan(0.10)
    p = vehicle_plant(params).params
    hold_n_m = p.vehicle.mass_kg * G * math.sin(grade) * p.vehicle.wheel_radius_m / 4
    plant = Plant(p)
    plant.hold_vector(RoadInput.flat(p.tyre, grade_rad=grade,
                                        external_wheel_torque_n_m=(hold_n_m,) * 4), 3.0)
    # held: the body moves less than 1 mm/s (the wheels turn at the tiny slip speed that carries
    # the force, a known property of slip-based tyre models at standstill)
    assert abs(plant.state[VX]) < 1e-3
    # half of it: the car rolls back with a = (4 T' / R - M g sin a + F_rr) / m_eff, F_rr
    # opposing the backward motion. F_rr sets in through the smooth sign s(v / v_roll); for
    # v = a t its missing impulse is F_rr v_roll / |a| (the integral of 1 - z / sqrt(1 + z^2)
    # over z > 0 is 1), which the reference includes.
    plant = Plant(p)
    t = 2.0
    plant.hold_vector(RoadInput.flat(p.tyre, grade_rad=grade,
                                        external_wheel_torque_n_m=(0.5 * hold_n_m,) * 4), t)
    f_rr = p.vehicle.rolling_resistance_coefficient * p.vehicle.mass_kg * G * math.cos(grade)
    f_net = 4 * 0.5 * hold_n_m / p.vehicle.wheel_radius_m \
        - p.vehicle.mass_kg * G * math.sin(grade) + f_rr
    a = f_net / effective_mass(p)
    expected = a * t - f_rr * p.vehicle.rolling_resistance_speed_scale_m_per_s / abs(a) \
        / effective_mass(p)
    # aero drag at the final speed (< 1 m/s) is neglected in the closed form: bound it
    aero_bound = 0.5 * p.vehicle.air_density_kg_per_m3 * p.vehicle.frontal_area_m2 \
        * p.vehicle.drag_coefficient * 1.0 ** 2
    assert aero_bound < 0.002 * abs(f_net)
    # 0.3 %: neglected aero (< 0.2 %) and tyre slip dynamics
    assert plant.state[VX] == pytest.approx(expected, rel=3e-3)


def test_steady_turn_yaw_rate_matches_linear_bicycle(params):
    # no drag, no rolling resistance: the speed stays ~ constant without drive torque
    plant = vehicle_plant(params, drag_coefficient=0.0, rolling_resistance_coefficient=0.0)
    p = plant.params.vehicle
    v0, delta = 15.0, math.radians(0.5)
    plant.set_speed(v0)
    plant.hold_vector(RoadInput.flat(plant.params.tyre, steering_angle_rad=delta), 6.0)
    vx = plant.state[VX]
    # r = v delta / (L + K v^2), K = M (l_r / C_f - l_f / C_r) / L with axle stiffness C = 2 c
    c_f, c_r = 2 * p.cornering_stiffness_front_n_per_rad, 2 * p.cornering_stiffness_rear_n_per_rad
    k_us = p.mass_kg * (p.cg_to_rear_axle_m / c_f - p.cg_to_front_axle_m / c_r) / p.wheelbase_m
    expected = vx * delta / (p.wheelbase_m + k_us * vx ** 2)
    assert vx * plant.state[YAW_RATE] < 0.1 * G  # "low lateral acceleration": < 0.1 g
    assert plant.state[YAW_RATE] > 0  # delta > 0 turns right: positive (SAE) yaw rate
    # 1 %: the bicycle model is the small-angle linearisation of the same tyres; the residual is
    # the smooth saturation (< 0.2 % at 0.07 g), atan vs angle and the load transfer's effect.
    assert plant.state[YAW_RATE] == pytest.approx(expected, rel=0.01)


def test_normal_loads_sum_to_weight_and_split_by_geometry(params):
    plant = vehicle_plant(params)
    p = plant.params.vehicle
    road = RoadInput.flat(plant.params.tyre)
    n = plant.normal_loads_n(road)
    # at rest: front axle M g l_r / L, rear M g l_f / L, left = right
    assert n[0] + n[1] == pytest.approx(p.mass_kg * G * p.cg_to_rear_axle_m / p.wheelbase_m)
    assert n[2] + n[3] == pytest.approx(p.mass_kg * G * p.cg_to_front_axle_m / p.wheelbase_m)
    assert n[0] == pytest.approx(n[1]) and n[2] == pytest.approx(n[3])
    # accelerating, braking and turning on a grade, the loads balance the body as a rigid
    # body's equations say, written as balances (not as the code's transfer formula): the sum
    # carries M g cos(grade); about the centre of gravity, the pitch moment of the axle loads
    # takes the inertial and grade forces acting at the CG height h, and the roll moment of
    # the side loads over the half track the lateral force at h
    for ax, ay, grade in ((3.0, 0.0, 0.0), (-5.0, 2.0, 0.1), (1.0, -4.0, -0.05)):
        plant.state[AX_FILT], plant.state[AY_FILT] = ax, ay
        r = RoadInput.flat(plant.params.tyre, grade_rad=grade)
        n = plant.normal_loads_n(r)
        m, h = p.mass_kg, p.cg_height_m
        assert np.sum(n) == pytest.approx(m * G * math.cos(grade), rel=1e-12)
        front, rear = n[0] + n[1], n[2] + n[3]
        left, right = n[0] + n[2], n[1] + n[3]
        pitch = rear * p.cg_to_rear_axle_m - front * p.cg_to_front_axle_m
        assert pitch == pytest.approx(h * m * (ax + G * math.sin(grade)), rel=1e-12, abs=1e-9)
        roll = (left - right) * p.track_width_m / 2
        assert roll == pytest.approx(h * m * ay, rel=1e-12, abs=1e-9)
        assert (n[0] > n[1]) == (ay > 0)  # right-turn acceleration loads the left wheels


@pytest.mark.parametrize('surface', [(10.0, 1.9, 1.0, 0.97), (12.0, 2.3, 0.82, 1.0),
                                     (5.0, 2.0, 0.3, 1.0), (4.0, 2.0, 0.1, 1.0)])
def test_magic_formula_peak_at_expected_slip(surface):
    b, c, d, e = surface
    # Peak where C atan(phi) = pi/2: phi(l) = B l - E (B l - atan(B l)) = tan(pi / (2 C)),
    # solved here by bisection (phi is increasing for E <= 1).
    target = math.tan(math.pi / (2 * c))
    lo, hi = 0.0, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        phi = b * mid - e * (b * mid - math.atan(b * mid))
        lo, hi = (mid, hi) if phi < target else (lo, mid)
    lam_peak = 0.5 * (lo + hi)
    grid = np.linspace(0.0, 1.0, 200001)
    mu = np.array([magic_formula(x, b, c, d, e) for x in grid])
    assert grid[np.argmax(mu)] == pytest.approx(lam_peak, abs=1e-5)  # grid step 5e-6
    assert mu.max() == pytest.approx(d, rel=1e-9)
    assert magic_formula(-0.1, b, c, d, e) == pytest.approx(-magic_formula(0.1, b, c, d, e))

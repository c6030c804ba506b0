"""Energy balance of the whole plant over a run with acceleration and regenerative braking.

battery chemistry + external work = battery loss + copper + friction + road + grade + tyre
                                    + brakes + change of magnetic, kinetic and DC-link energy

The loss terms are integrated by the kernel; the stored energies are computed here from the end
states with an independent inversion of the inductance matrix.
"""
import numpy as np
import pytest

from ev_plant import laws
from ev_plant.layout import OMEGA_W, PSI, V_C, VX, VY, YAW_RATE
from ev_plant.plant import Plant, RoadInput
from tests.conftest import replace

V_PER_HZ = laws.RATED_VOLTS_PER_HZ


def magnetic_energy(x, m):
    """sum over motors of 0.75 psi^T L^-1 psi (the 3/2 of alpha-beta times 1/2 i^T L i)."""
    l_inv = np.linalg.inv(np.array([[m.l_s_h, m.l_m_h], [m.l_m_h, m.l_r_h]]))
    w = 0.0
    for k in range(4):
        psa, psb, pra, prb = x[PSI + 4 * k:PSI + 4 * k + 4]
        for ps, pr in ((psa, pra), (psb, prb)):
            v = np.array([ps, pr])
            w += 0.75 * v @ l_inv @ v
    return w


def kinetic_energy(x, p, vehicle):
    j_eq = p.vehicle.wheel_inertia_kg_m2 + p.vehicle.gear_ratio ** 2 * p.motor.j_kg_m2
    e = 0.5 * j_eq * np.sum(x[OMEGA_W:OMEGA_W + 4] ** 2)
    if vehicle:
        e += 0.5 * p.vehicle.mass_kg * (x[VX] ** 2 + x[VY] ** 2) \
            + 0.5 * p.vehicle.yaw_inertia_kg_m2 * x[YAW_RATE] ** 2
    return e


# Ramps the drive can follow: motor_only spins four bare rotors, the car needs ~2 s for 3 m/s.
@pytest.mark.parametrize('mechanics,f_hz,t_up_s,steer,grade', [
    ('motor_only', 20.0, 1.0, 0.0, 0.0),
    ('motor_only', 20.0, 1.0, 0.0, 0.05),
    ('vehicle', 3.0, 3.0, 0.03, 0.02),
])
def test_energy_balance_accelerate_and_brake(params, mechanics, f_hz, t_up_s, steer, grade):
    p = replace(params, sim={'mechanics': mechanics})
    plant = Plant(p)
    x0 = plant.state.copy()
    ts = p.sim.ts_s
    road = RoadInput.flat(p.tyre, grade_rad=grade, steering_angle_rad=steer)
    up = laws.vf_sigma_delta(0.0, f_hz, 0.6 * t_up_s, V_PER_HZ, 10.0, ts)
    up_r = up.copy()
    plant.advance(up, up_r, road, n_ticks=int(round(t_up_s / p.sim.tc_s)))
    # Braking: the supply frequency falls below the rotor's, the motors generate.
    down_l = laws.vf_sigma_delta(f_hz, 0.2 * f_hz, 0.5 * t_up_s, V_PER_HZ, 10.0, ts,
                                 t_ramp_start_s=t_up_s)
    down_r = down_l.copy()
    down_l.state[:] = up.state
    down_r.state[:] = up_r.state
    plant.advance(down_l, down_r, road, n_ticks=int(round(0.7 * t_up_s / p.sim.tc_s)))
    led = plant.energy_ledger()
    # braking did return energy (the DC link filters the switching ripple, so "returned" is
    # regeneration only: ~2 % of the drawn energy on the 5 % grade, more on the flat)
    assert led.terminal_in_j > 0.01 * led.terminal_out_j
    c = p.battery.dc_link_capacitance_f
    stored = (magnetic_energy(plant.state, p.motor) - magnetic_energy(x0, p.motor)
              + kinetic_energy(plant.state, p, mechanics == 'vehicle')
              - kinetic_energy(x0, p, mechanics == 'vehicle')
              + 0.5 * c * (plant.state[V_C] ** 2 - x0[V_C] ** 2))
    losses = (led.battery_loss_j + led.copper_j + led.friction_j + led.road_j + led.grade_j
              + led.tyre_j + led.brake_j)
    supplied = led.chemical_j + led.external_j
    throughput = led.terminal_out_j + led.terminal_in_j
    # 0.5 % of the energy that crossed the terminals (the bound); with RK4 at h = ts
    # the observed residual is ~1e-8 relative.
    assert supplied == pytest.approx(losses + stored, abs=0.005 * throughput)
    # Battery terminal energy equals chemistry minus its resistive loss.
    assert led.terminal_out_j - led.terminal_in_j == pytest.approx(
        led.chemical_j - led.battery_loss_j, abs=1e-6 * throughput)
    if grade:
        assert led.grade_j != 0.0
    if mechanics == 'vehicle':
        assert led.tyre_j > 0.0

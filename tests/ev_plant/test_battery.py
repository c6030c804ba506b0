"""DC bus: OCV table lookup, charge conservation with the DC-link capacitor, the bus drop."""
import numpy as np
import pytest

from ev_plant import laws
from ev_plant.battery import open_circuit_voltage, pack_battery
from ev_plant.layout import Q_DC, SM_I_DC, SM_I_DC_MEAN, SM_VDC, SOC, V_C
from ev_plant.plant import Plant, RoadInput


def test_ocv_lookup_matches_numpy_interp(params):
    soc_bp, ocv = pack_battery(params.battery)
    # np.interp is the second method: same piecewise-linear, end-clamped definition.
    for soc in np.linspace(-0.1, 1.1, 241):
        assert open_circuit_voltage(soc, soc_bp, ocv) == pytest.approx(
            np.interp(soc, soc_bp, ocv), abs=1e-12)


def test_charge_is_conserved_on_the_bus_and_the_capacitor_carries_only_the_ripple(params):
    plant = Plant(params)
    law = laws.vf_sigma_delta(0.0, 20.0, 0.3, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V,
                              params.sim.ts_s)
    b = params.battery
    v0 = plant.state[V_C]
    s = plant.advance(law, law.copy(), RoadInput.flat(params.tyre), n_ticks=500).array
    charge_c = plant.state[Q_DC] + plant.state[Q_DC + 1]
    assert charge_c > 1.0
    # Kirchhoff at the bus node: the battery's charge went to the inverters or the capacitor,
    # Q_bat = Q_dc + C (v_C,end - v_C,0); dSOC = -Q_bat / (3600 C_Ah). SOC, the inverter charge
    # counters and v_C are three separately integrated states.
    q_bat = charge_c + b.dc_link_capacitance_f * (plant.state[V_C] - v0)
    assert b.soc_initial - plant.state[SOC] == pytest.approx(q_bat / (3600 * b.capacity_ah),
                                                             rel=1e-9)
    # The capacitor filters: with R_b C = 5 Ts the battery current (from the bus voltage
    # sampled at period starts) ripples far less than the inverters' pulsed DC current; a
    # first-order filter at 1 / (2 pi R_b C) = 640 Hz passes < 1/3 of the 20 kHz content.
    per = params.sim.periods_per_tick
    i_dc = s[:, SM_I_DC_MEAN] + s[:, SM_I_DC_MEAN + 1]
    soc_bp, ocv = pack_battery(b)
    q_before = np.concatenate(([0.0], np.cumsum(i_dc)[:-1])) * params.sim.ts_s
    v_ocv = np.interp(b.soc_initial - q_before / (3600 * b.capacity_ah), soc_bp, ocv)
    # and the capacitor does filter: the battery current's ripple is below the inverters'
    i_bat = (v_ocv - s[:, SM_VDC]) / b.r_internal_ohm
    i_inv = s[:, SM_I_DC] + s[:, SM_I_DC + 1]
    ripple_bat = np.abs(np.diff(i_bat[per * 50:])).mean()
    ripple_inv = np.abs(np.diff(i_inv[per * 50:])).mean()
    assert ripple_bat < 0.33 * ripple_inv

"""Battery: OCV table lookup, coulomb counting and the bus voltage drop."""
import numpy as np
import pytest

from ev_plant import laws
from ev_plant.battery import open_circuit_voltage, pack_battery
from ev_plant.layout import Q_DC, SM_I_DC, SM_I_DC_MEAN, SM_VDC, SOC
from ev_plant.plant import Plant, RoadInput


def test_ocv_lookup_matches_numpy_interp(params):
    soc_bp, ocv = pack_battery(params.battery)
    # np.interp is the second method: same piecewise-linear, end-clamped definition.
    for soc in np.linspace(-0.1, 1.1, 241):
        assert open_circuit_voltage(soc, soc_bp, ocv) == pytest.approx(
            np.interp(soc, soc_bp, ocv), abs=1e-12)


def test_soc_follows_coulomb_count_and_bus_voltage_follows_resistance(params):
    plant = Plant(params)
    law = laws.vf_sigma_delta(0.0, 20.0, 0.3, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V,
                              params.sim.ts_s)
    s = plant.advance(law, law.copy(), RoadInput.flat(params.tyre), n_ticks=500).array
    charge_c = plant.state[Q_DC] + plant.state[Q_DC + 1]
    assert charge_c > 1.0
    # dSOC = -Q / (3600 C_Ah): SOC and the charge counters are integrated separately.
    assert params.battery.soc_initial - plant.state[SOC] == pytest.approx(
        charge_c / (3600 * params.battery.capacity_ah), rel=1e-9)
    # v_dc = OCV(SOC) - R i_bat at every sample, with SOC at each period start rebuilt from the
    # recorded mean DC currents (a coulomb count of the samples themselves).
    i_bat = s[:, SM_I_DC] + s[:, SM_I_DC + 1]
    i_mean = s[:, SM_I_DC_MEAN] + s[:, SM_I_DC_MEAN + 1]
    q_before = np.concatenate(([0.0], np.cumsum(i_mean)[:-1])) * params.sim.ts_s
    soc = params.battery.soc_initial - q_before / (3600 * params.battery.capacity_ah)
    soc_bp, ocv = pack_battery(params.battery)
    # 1e-6 V: the rebuilt SOC is exact at period starts up to rounding; OCV slope ~ 170 V/SOC.
    np.testing.assert_allclose(s[:, SM_VDC],
                               np.interp(soc, soc_bp, ocv) - params.battery.r_internal_ohm * i_bat,
                               rtol=0, atol=1e-6)

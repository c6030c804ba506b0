"""Battery metering as a battery management system meters it, the commutation counts and the
initial bus voltage, from recorded bags."""
import numpy as np
import pytest

from ev_common.switching import VECTOR_SWITCHES
from ev_rig.analysis.metrics import load_run
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve


@pytest.fixture(scope='module')
def step_bag(tmp_path_factory):
    """The paper route to 4.5 s: the start, the straight and the 70 -> 50 km/h step at 4 s,
    where the motors regenerate."""
    d = tmp_path_factory.mktemp('meter')
    r = resolve(Scenario(mechanics='motor_only', duration_s=4.5))
    return r, run(r, d / 'b.mcap', progress=False).bag_path


def test_each_tick_meters_its_net_terminal_energy_one_way(step_bag):
    """Per tick, the terminal energy (chemistry less the cells' resistive loss, an independent
    integral) moves drawn or returned, never both, by exactly that amount (to rounding: the
    two integrals differ by RK4's error only, 1e-9 J of ~100 J per tick)."""
    _r, bag = step_bag
    st = load_run(bag).state
    d_out = np.diff(st['terminal_energy_out_j'])
    d_in = np.diff(st['terminal_energy_in_j'])
    net = np.diff(st['chemical_energy_j'] - st['battery_loss_j'])
    assert np.all((d_out == 0.0) | (d_in == 0.0))
    assert np.all(d_out >= 0.0) and np.all(d_in >= 0.0)
    np.testing.assert_allclose(d_out - d_in, net, atol=1e-6)
    assert d_in.sum() > 1e3 and d_out.sum() > 1e4           # regeneration at the 4 s step
    total = st['terminal_energy_out_j'][-1] - st['terminal_energy_in_j'][-1]
    assert total == pytest.approx(st['chemical_energy_j'][-1] - st['battery_loss_j'][-1],
                                  rel=1e-9)


def test_metered_energy_does_not_depend_on_the_substep(params):
    """motor_only: an open-loop V/f start to 20 Hz and a ramp down to 4 Hz (the motors
    regenerate), with
    one and with two RK4 substeps per switching period: drawn and returned agree within the
    integration error (1e-4 relative; observed 5e-6 and 1.5e-5: RK4 at h = Ts on the DC
    link's h / (R_b C) = 0.2. The vector sequence depends on time only, so the two runs switch
    alike). A sign split taken at every integration stage would count the DC-link
    ripple, which h resolves differently."""
    from ev_plant import laws
    from ev_plant.plant import Plant, RoadInput
    ts = params.sim.ts_s
    metered = []
    for h in (ts, ts / 2):
        p = params.with_sim(h_s=h, mechanics='motor_only')
        plant = Plant(p)
        road = RoadInput.flat(p.tyre)
        up = laws.vf_sigma_delta(0.0, 20.0, 0.6, 6.5, 10.0, ts)
        up_r = up.copy()
        plant.advance(up, up_r, road, n_ticks=1000)
        down, down_r = (laws.vf_sigma_delta(20.0, 4.0, 0.5, 6.5, 10.0, ts, t_ramp_start_s=1.0)
                        for _ in range(2))
        down.state[:], down_r.state[:] = up.state, up_r.state
        plant.advance(down, down_r, road, n_ticks=700)
        led = plant.energy_ledger()
        metered.append((led.terminal_out_j, led.terminal_in_j))
    assert metered[0][1] > 0.01 * metered[0][0]              # it did regenerate
    np.testing.assert_allclose(metered[1], metered[0], rtol=1e-4)


def test_commutations_are_the_leg_transitions_of_the_vector_sequence(step_bag):
    """The plant's commutation count of each leg equals the number of changes of that leg's
    switch state in the recorded vector sequence (from V0, the inverters' state at rest)."""
    _r, bag = step_bag
    d = load_run(bag)
    for side in ('left', 'right'):
        vectors = d.sample(f'vector_{side}').astype(int)
        legs = np.vstack([[0, 0, 0], VECTOR_SWITCHES[vectors]])
        changes = np.sum(np.diff(legs, axis=0) != 0, axis=0)
        counted = [d.state[f'commutations_{side}_{leg}'][-1] for leg in 'abc']
        np.testing.assert_array_equal(counted, changes)
        assert changes.min() > 1000


def test_initial_state_has_the_bus_voltage(step_bag):
    """/plant/state at t0 carries the bus at rest: the open-circuit voltage of the initial SOC
    (no current flows yet), not a NaN."""
    from ev_plant.battery import open_circuit_voltage, pack_battery
    r, bag = step_bag
    v0 = load_run(bag).state['v_dc_v'][0]
    bp, ocv = pack_battery(r.plant.battery)
    assert v0 == open_circuit_voltage(r.plant.battery.soc_initial, bp, ocv)

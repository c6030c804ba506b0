"""Datasheet device data (ev_plant.devices) and the plant's inverter built on it: the curves as
the data file has them, the kernel's grid against a direct interpolation, the plant's losses
against a hand computation from the curves, the named errors, and the bag's record."""
import json
import os

import numpy as np
import pytest

from ev_common.config import ConfigError, config_dir
from ev_plant import devices as D
from ev_plant.inverter import (
    commutation_energy,
    conducting,
    device_drop,
    held_drop,
    hold_leg,
    lossy_alpha_beta_voltage,
)
from ev_plant.layout import N_DEVICES, N_WORK, TH_J
from ev_plant.params import load_plant_params
from ev_plant.plant import Plant, RoadInput
from ev_plant.power_thermal import set_segments
from tests.conftest import replace

PART = 'Infineon_FF200R12KE3'


@pytest.fixture(scope='module')
def part():
    return D.load_part(PART)


@pytest.fixture(scope='module')
def lossy():
    return load_plant_params(os.pathsep.join(
        str(config_dir() / f) for f in ('plant.yaml', 'inverter_losses.plant.yaml')))


def test_the_curves_are_the_data_files(part):
    """The part's output characteristics and switching energies are the file's points (read
    here with json alone): v against i at each of its temperatures, E against i at 600 V."""
    raw = json.loads((D.data_dir() / f'{PART}.json').read_text())
    assert part.i_nom_a == raw['i_cont'] == 200
    for curve, entry in zip(part.igbt_channel, raw['switch']['channel']):
        v, i = entry['graph_v_i']
        assert curve.t_j_degc == entry['t_j']
        assert sorted(zip(curve.x, curve.y)) == sorted(zip(map(float, i), map(float, v)))
    for key, device in (('e_on', 'switch'), ('e_off', 'switch'), ('e_rr', 'diode')):
        entry = next(e for e in raw[device][key] if e['dataset_type'] == 'graph_i_e')
        assert getattr(part, key).x == tuple(map(float, entry['graph_i_e'][0]))
        assert getattr(part, key).v_test_v == entry['v_supply'] == 600
    assert [r for r, _tau in part.igbt_foster] == raw['switch']['thermal_foster']['r_th_vector']


def test_the_drop_is_the_datasheets_curve_at_its_temperatures_and_between(part):
    """At 25 and 125 C the drop is the digitized curve (np.interp of its points); at 75 C the
    mean of the two (linear in T_j); at 175 C the 25-125 C slope continued."""
    i = np.array([10.0, 50.0, 150.0, 300.0])
    at = {}
    for c in part.igbt_channel:
        at[c.t_j_degc] = np.interp(i, c.x, c.y)
        np.testing.assert_allclose(D.drop_curve(part.igbt_channel, c.t_j_degc, i), at[c.t_j_degc],
                                   rtol=1e-12)
    np.testing.assert_allclose(D.drop_curve(part.igbt_channel, 75.0, i),
                               0.5 * (at[25.0] + at[125.0]), rtol=1e-12)
    np.testing.assert_allclose(D.drop_curve(part.igbt_channel, 175.0, i),
                               at[125.0] + 0.5 * (at[125.0] - at[25.0]), rtol=1e-12)


def _kernel_arrays(p):
    """The kernel's vehicle vector and a plant state of ``p`` (the devices at their initial
    junction temperatures)."""
    plant = Plant(p)
    return plant.arrays(RoadInput.flat(p.tyre)).vehicle, plant.state


def test_the_kernels_grid_is_the_curve(part, lossy):
    """The kernel's lookup on its 256-point grid against the curves interpolated directly:
    within 0.5 % of the drop and of the energy from 5 A to 390 A (the grid's steps against the
    digitized points' curvature; the knee below 5 A is coarser), at the overlay's 125 C and,
    the junctions moved, at 75 C (between the data's two temperatures)."""
    vp, x = _kernel_arrays(lossy)
    i = np.linspace(5.0, 390.0, 157)
    v_t = D.drop_curve(part.igbt_channel, 125.0, i)
    v_d = D.drop_curve(part.diode_channel, 125.0, i)
    on = D.energy_curve(part.e_on, i) + D.energy_curve(part.e_rr, i)
    off = D.energy_curve(part.e_off, i)
    for k, a in enumerate(i):
        assert device_drop(1, a, vp, x, 0) == pytest.approx(v_t[k], rel=5e-3)  # upper IGBT
        assert device_drop(0, a, vp, x, 0) == pytest.approx(v_d[k], rel=5e-3)  # lower diode
        # a rise with the current out of the leg: diode to IGBT, at 600 V and at 300 V
        assert commutation_energy(0, 1, a, 600.0, vp) == pytest.approx(on[k], rel=5e-3)
        assert commutation_energy(0, 1, a, 300.0, vp) == pytest.approx(on[k] / 2, rel=5e-3)
        assert commutation_energy(1, 0, a, 600.0, vp) == pytest.approx(off[k], rel=5e-3)
    x[TH_J:TH_J + N_DEVICES] = 75.0
    set_segments(x, vp)
    v_t = D.drop_curve(part.igbt_channel, 75.0, i)
    for k, a in enumerate(i):
        assert device_drop(0, -a, vp, x, 4) == pytest.approx(v_t[k], rel=5e-3)  # lower IGBT


def test_the_conduction_loss_is_the_hand_sum_over_the_legs(part, lossy):
    """A vector with given leg currents: the plant's conduction loss is sum |i_k| v(|i_k|)
    with each leg's conducting device (IGBT where the current flows through the switch that
    is on, else the diode), its curve read here by np.interp of the data's 125 C points."""
    vp, x = _kernel_arrays(lossy)
    i_alpha, i_beta = 150.0, -40.0
    ia = i_alpha
    ib = -0.5 * i_alpha + 0.5 * np.sqrt(3.0) * i_beta
    ic = -0.5 * i_alpha - 0.5 * np.sqrt(3.0) * i_beta
    igbt = next(c for c in part.igbt_channel if c.t_j_degc == 125.0)
    diode = next(c for c in part.diode_channel if c.t_j_degc == 125.0)
    # V2 = (1, 1, 0): a (i > 0, upper on) IGBT; b (i < 0, upper on) diode; c (i < 0, lower
    # on) IGBT
    hand = (abs(ia) * np.interp(abs(ia), igbt.x, igbt.y)
            + abs(ib) * np.interp(abs(ib), diode.x, diode.y)
            + abs(ic) * np.interp(abs(ic), igbt.x, igbt.y))
    wk = np.zeros(N_WORK)
    for leg, (s, i) in enumerate(zip((1, 1, 0), (ia, ib, ic))):
        hold_leg(s, i, vp, x, wk, leg)      # the period's start: these currents
    _va, _vb, loss = lossy_alpha_beta_voltage(1, 1, 0, 600.0, i_alpha, i_beta, wk, 0)
    assert ib < 0 < ia and ic < 0
    assert loss == pytest.approx(hand, rel=5e-3)


def _conduction_along_a_ripple(vp, x):
    """The conduction energy (J) of a leg whose current is a 100 A, 50 Hz sine with a ripple
    of +/-6 A about it, rising over one 50 us period (upper switch on) and falling over the
    next (lower on), 16 points per period: (held for each period, ev_plant.inverter.held_drop,
    and read at every instant from the curve, device_drop)."""
    ts, w = 50e-6, 2.0 * np.pi * 50.0
    wk = np.zeros(N_WORK)
    held = exact = 0.0
    for k in range(400):                 # one fundamental period
        s = 1 if k % 2 == 0 else 0
        r0, r1 = (-6.0, 6.0) if s == 1 else (6.0, -6.0)
        i0 = 100.0 * np.sin(w * k * ts) + r0
        i1 = 100.0 * np.sin(w * (k + 1) * ts) + r1
        hold_leg(s, i0, vp, x, wk, 0)
        for f in (np.arange(16) + 0.5) / 16:
            i = i0 + f * (i1 - i0)
            held += held_drop(conducting(s, i), abs(i), wk, 0) * abs(i) * ts / 16
            exact += device_drop(s, i, vp, x, 0) * abs(i) * ts / 16
    return held, exact


def test_the_drop_held_for_a_period_follows_the_curve_over_a_ripple(lossy):
    """The kernel reads each device's curve once per switching period, as its line about the
    period's starting current (ev_plant.inverter.held_drop). Over a fundamental with a
    ripple of 12 A per period (a composed DTC run's median change of a leg's current per
    50 us period is 12 A) the held lines' conduction energy against the curve read at every
    instant: within 1 % (observed 0.06 % here, 0.5 % along the leg currents of a 1 s DTC start,
    which dwell near the knee: the lines are chords where the curves bend, at their knee and
    at the digitized points); with the hand values' straight lines, equal to rounding
    (1e-12)."""
    vp, x = _kernel_arrays(lossy)
    held, exact = _conduction_along_a_ripple(vp, x)
    assert held == pytest.approx(exact, rel=0.01)
    hand = replace(lossy, inverter={'part': '', 'igbt_threshold_v': 0.9, 'igbt_slope_ohm': 0.005,
                                    'diode_threshold_v': 0.8, 'diode_slope_ohm': 0.004})
    held, exact = _conduction_along_a_ripple(*_kernel_arrays(hand))
    assert held == pytest.approx(exact, rel=1e-12)


def test_a_part_not_in_the_data_is_a_named_error_that_lists_the_parts(tmp_path):
    bad = tmp_path / 'bad.plant.yaml'
    bad.write_text('plant:\n  ros__parameters:\n    inverter:\n      part: Nope_XYZ\n')
    with pytest.raises(ConfigError, match=r"unknown device part 'Nope_XYZ'.*FF200R12KE3"):
        load_plant_params(os.pathsep.join([str(config_dir() / 'plant.yaml'), str(bad)]))


def test_a_part_with_hand_values_too_is_a_named_error(tmp_path):
    bad = tmp_path / 'bad.plant.yaml'
    bad.write_text('plant:\n  ros__parameters:\n    inverter:\n'
                   f'      part: {PART}\n      igbt_threshold_v: 0.8\n')
    with pytest.raises(ConfigError, match='hand values igbt_threshold_v must then stay 0'):
        load_plant_params(os.pathsep.join([str(config_dir() / 'plant.yaml'), str(bad)]))


def test_a_missing_curve_is_a_named_error(tmp_path, monkeypatch):
    """A transistor file without the diode's recovery energy: the part is refused, naming the
    curve."""
    raw = json.loads((D.data_dir() / f'{PART}.json').read_text())
    raw['diode']['e_rr'] = []
    folder = tmp_path / 'data'
    folder.mkdir()
    (folder / 'Test_NoErr.json').write_text(json.dumps(raw))
    monkeypatch.setattr(D, 'data_dir', lambda: folder)
    D.available_parts.cache_clear()
    D.load_part.cache_clear()
    try:
        with pytest.raises(D.DeviceDataError, match=r"'Test_NoErr': no e_rr curve"):
            D.load_part('Test_NoErr')
    finally:
        D.available_parts.cache_clear()
        D.load_part.cache_clear()


def test_the_bag_records_the_part_and_where_its_curves_are_extrapolated(lossy):
    """A run's metadata names the part, the data's version, the curves' conditions and the
    extrapolations (rig.devices); a run with hand values has no such record."""
    import yaml

    from ev_rig.compose.scenario import Scenario, resolve
    plant = os.pathsep.join(str(config_dir() / f)
                            for f in ('plant.yaml', 'inverter_losses.plant.yaml'))
    meta = resolve(Scenario(duration_s=0.1, plant_params_file=plant)).metadata()
    rec = yaml.safe_load(meta['rig.devices']['yaml'])
    assert rec['part'] == PART and rec['data'] == f'transistordatabase {D.data_version()}'
    assert rec['switching_energies']['e_on']['v_test_v'] == 600.0
    assert any('E_on: below' in n for n in rec['extrapolated'])
    assert 'rig.devices' not in resolve(Scenario(duration_s=0.1)).metadata()

"""DTFC, DTNC and the FL / ANN speed controllers in closed loop, the DTNC and ANN training
recipes, and named errors for bad controller files or names."""
import dataclasses

import numpy as np
import pytest

from ev_common.config import ConfigError
from ev_common.topics import CONTRACT_VERSION
from ev_controllers import dtnc
from ev_controllers.fuzzy import data_file
from ev_controllers.inverter_controller import make_law
from ev_controllers.neural import NetworkError, load_mlp
from ev_controllers.params import DtncParams, load_inverter_controller_params
from ev_controllers.speed import ANN_SIZES
from ev_plant.host import PlantHost
from ev_plant.plant import PlantError
from ev_rig.analysis.metrics import load_run
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve
from ev_rig.studies.train import (
    DTNC_DEFAULTS,
    dtnc_datasets,
    lookup_bound,
    make_dtc_bags,
    speed_ann_dataset,
    split,
    train_dtnc,
    vector_agreement,
)


@pytest.fixture(scope='module')
def dtc_bags(tmp_path_factory):
    """The DTNC training recipe's step 1: conventional DTC + PI runs of three kinds (motor_only,
    vehicle, unequal motors), by kind."""
    return make_dtc_bags(tmp_path_factory.mktemp('dtc'))


@pytest.mark.parametrize('torque, speed', [('dtfc', 'pi'), ('dtnc', 'fl'), ('dtc', 'ann')])
def test_closed_loop_tracks_torque_and_speed(tmp_path, torque, speed):
    """The paper route's start and first straight (70 km/h from 2 s). On the straight
    [2.5, 3.5) s the speed is constant, so the mean electromagnetic torque of each motor must
    equal its closed-form load: T_L = R_w (m g C_rr + rho C_d A v^2 / 2) / 4 + f omega
    (within 2 %: the rolling-resistance smoothing near standstill and the small speed ripple).
    The torque follows its reference within the sampled comparator's reach (rms < 25 N m: one
    50 us period moves it by ~30 N m) and the wheels hold their reference within 0.5 %."""
    bag = tmp_path / 'run.mcap'
    r = resolve(Scenario(route='paper_route', mechanics='motor_only', torque_controller=torque,
                         speed_controller=speed, duration_s=3.5))
    run(r, bag, progress=False)
    d = load_run(bag)
    v, m = r.plant.vehicle, r.plant.motor
    speed_m_per_s = 70.0 / 3.6
    load = (v.wheel_radius_m * (v.mass_kg * 9.81 * v.rolling_resistance_coefficient
                                + 0.5 * v.air_density_kg_per_m3 * v.drag_coefficient
                                * v.frontal_area_m2 * speed_m_per_s ** 2) / 4
            + m.friction_n_m_s_per_rad * speed_m_per_s / v.wheel_radius_m)
    n = len(d.t_cmd)
    per = d.samples.shape[0] // n
    steady = np.repeat(d.t_cmd >= 2.5, per)
    for i, w in enumerate(('fl', 'fr', 'rl', 'rr')):
        torque_n_m = d.sample(f'torque_n_m_{w}')[:n * per]
        assert torque_n_m[steady].mean() == pytest.approx(load, rel=0.02)
        t_ref = np.repeat(d.torque_ref[:n, i], per)
        assert np.sqrt(np.mean((torque_n_m[steady] - t_ref[steady]) ** 2)) < 25.0
        hold = d.t_cmd >= 2.5
        speed_err = np.abs(d.wheel_speed[1:n + 1, i] - d.wheel_ref[:n, i])[hold]
        assert np.max(speed_err / d.wheel_ref[:n, i][hold]) < 5e-3


@pytest.fixture(scope='module')
def held_out(dtc_bags):
    """The recipe's held-out samples, clipped as the shipped net's law clips them, and each
    sample's kind (read once for the module's tests)."""
    bags = dtc_bags
    paths = [b for kind_bags in bags.values() for b in kind_bags]
    kinds = np.array([k for k, kind_bags in bags.items() for _b in kind_bags])
    x, _t, vectors, group = dtnc_datasets(paths)
    tr, te = split(len(x), DTNC_DEFAULTS['seed'], DTNC_DEFAULTS['train'],
                   DTNC_DEFAULTS['test'])
    net = dtnc.load_dtnc_net(data_file('dtnc_weights.npz'))
    clip = np.array(net.info['input_clip'])
    return net, dtnc.clip_inputs(x, clip), vectors, kinds[group], tr, te, clip


def test_dtnc_agrees_with_dtc_on_held_out_samples_of_each_kind(held_out):
    """The shipped net against DTC's own choices on samples it was not trained on, of each kind
    of run. A memoryless map cannot reproduce DTC's hysteresis (inside a band the choice
    depends on the comparator's memory); what one reaches is measured by a second method, the
    best binned majority-vote table on the same inputs and training samples
    (ev_rig.studies.train.lookup_bound, 56-68 % here). On each kind the net must reach 90 % of that
    bound (measured 94-107 %), and 55 % over all (measured 63 %). Where the two torque inputs
    differ beyond the band (motors that disagree) it must beat the fixed best guess of those
    samples, DTC's most frequent vector there, by 10 points."""
    net, x, vectors, kind, tr, te, clip = held_out
    assert vector_agreement(net, x[te], vectors[te]) >= 0.55
    for k in ('motor_only', 'vehicle', 'unequal'):
        held = te[kind[te] == k]
        assert held.size > 1000, k
        bound, _bins = lookup_bound(x[tr], vectors[tr], x[held], vectors[held], clip)
        assert 0.5 < bound < 0.9, (k, bound)
        rate = vector_agreement(net, x[held], vectors[held])
        assert rate >= 0.9 * bound, (k, rate, bound)
    differ = te[np.abs(x[te, 0] - x[te, 1]) > 0.5]
    assert differ.size > 3000
    guess = np.bincount(vectors[differ], minlength=8).max() / differ.size
    assert vector_agreement(net, x[differ], vectors[differ]) > guess + 0.1


def test_the_recipe_reproduces_the_shipped_weights(dtc_bags, held_out):
    """Retrained by the documented recipe and seed, the net chooses the shipped net's vector on
    99 % of the held-out samples and agrees with DTC as it does within half a point (the bags
    are the same messages; another BLAS may round the LM solves apart, and a rounding apart can
    move an accepted step). The shipped file records what it was trained on: this topic
    contract, its clips from the data, and a third of the samples telling the motors apart."""
    shipped = dtnc.load_dtnc_net(data_file('dtnc_weights.npz'))
    net, _acc_train, acc_test = train_dtnc(dtc_bags, DTNC_DEFAULTS['seed'],
                                           DTNC_DEFAULTS['train'], DTNC_DEFAULTS['test'],
                                           DTNC_DEFAULTS['iterations'])
    _net, x, _v, _k, _tr, te, _clip = held_out
    same = np.all((net.forward(x[te]) > 0.5) == (shipped.forward(x[te]) > 0.5), axis=1)
    assert np.mean(same) >= 0.99
    assert acc_test == pytest.approx(shipped.info['agreement_test'], abs=0.005)
    assert net.info['input_clip'] == pytest.approx(shipped.info['input_clip'], rel=1e-9)
    assert shipped.info['dataset'] == net.info['dataset']
    assert shipped.info['contract_version'] == CONTRACT_VERSION
    assert shipped.info['share_etem_differ_beyond_band'] > 0.3


def test_the_docs_show_the_shipped_nets_figures():
    """docs/controllers.md's DTNC table is the one the training command prints from the
    shipped file's figures (a retrained net whose page was not updated fails)."""
    from pathlib import Path

    from ev_rig.studies.train import dtnc_report
    page = (Path(__file__).resolve().parents[2] / 'docs' / 'controllers.md').read_text()
    table = [line for line in dtnc_report(dtnc.load_dtnc_net(
        data_file('dtnc_weights.npz')).info).splitlines() if line.startswith('|')]
    assert len(table) == 6 and '\n'.join(table) in page


def test_a_weights_file_of_another_contract_or_scaling_is_refused(tmp_path):
    """A DTNC weights file recorded on another topic contract's data, one without the clips of
    its scaling, or one whose scales are not the recipe's are refused, each by name."""
    net = dtnc.load_dtnc_net(data_file('dtnc_weights.npz'))
    cases = {
        'old.npz': ({**net.info, 'contract_version': 2}, net.input_scale,
                    'trained on topic contract v2 data'),
        'v1.npz': ({k: v for k, v in net.info.items() if k != 'contract_version'},
                   net.input_scale, 'contract v1 or v2 data'),
        'noclip.npz': ({k: v for k, v in net.info.items() if k != 'input_clip'},
                       net.input_scale, 'no input_clip'),
        'scale.npz': (net.info, np.array([1.0, 1.0, 0.01, np.pi]), 'are not a third of'),
    }
    p = load_inverter_controller_params(torque_controller='dtnc')
    for name, (info, scale, message) in cases.items():
        path = tmp_path / name
        dataclasses.replace(net, info=info, input_scale=scale).save(path)
        with pytest.raises(NetworkError, match=f'{name}: .*{message}'):
            make_law(dataclasses.replace(p, dtnc=DtncParams(str(path))), 5e-5)


def test_ann_speed_net_approximates_the_fuzzy_map():
    """The shipped 2-8-1 net against its training data, the FL map: RMS error below 0.05 of
    the map's +/-0.83 range (the map's kinks limit an 8-neuron net; measured 0.044)."""
    x, d = speed_ann_dataset()
    net = load_mlp(data_file('ann_speed_weights.npz'), ANN_SIZES)
    assert np.sqrt(np.mean((net.forward(x) - d) ** 2)) < 0.05


def test_missing_or_corrupt_weights_are_named_before_any_simulation(tmp_path):
    p = load_inverter_controller_params(torque_controller='dtnc')
    missing = dataclasses.replace(p, dtnc=DtncParams(str(tmp_path / 'none.npz')))
    with pytest.raises(NetworkError, match='none.npz: not found'):
        make_law(missing, 5e-5)
    bad = tmp_path / 'bad.npz'
    bad.write_bytes(b'garbage')
    with pytest.raises(NetworkError, match='bad.npz: unreadable'):
        make_law(dataclasses.replace(p, dtnc=DtncParams(str(bad))), 5e-5)


def test_unknown_controller_name_is_named():
    with pytest.raises(ConfigError, match="unknown torque controller 'dtxc'"):
        load_inverter_controller_params(torque_controller='dtxc')
    with pytest.raises(ConfigError, match="unknown speed controller 'pid'"):
        load_inverter_controller_params(speed_controller='pid')


def test_plant_refuses_a_command_for_another_table():
    """The plant hosts the law the controller names; a command whose table CRC differs from
    the plant's (different weights files) is refused, not run with the wrong net."""
    r = resolve(Scenario(torque_controller='dtnc'))
    host = PlantHost(r.plant, lambda name: make_law(r.controller, r.plant.sim.ts_s))
    law = make_law(r.controller, r.plant.sim.ts_s)
    host.set_law_command('left', 'dtnc', law.params.tolist() + [0.0, 0.0])
    params = law.params.copy()
    params[-1] += 1.0
    with pytest.raises(PlantError, match='table CRC-32'):
        host.set_law_command('left', 'dtnc', params.tolist() + [0.0, 0.0])

"""Train the rig's neural controllers by Levenberg-Marquardt (ev_controllers.neural.train_lm)
and write their shipped weights: ``python -m ev_rig.train {dtnc,speed_ann} [options]``.

DTNC (paper 3.1), dataset recipe:
1. a conventional DTC + PI run of the paper route in motor_only mechanics, recorded by the rig
   (made with the composed runner if ``--bag`` is not given; the graph gives the same bag);
2. from the bag, one sample per control tick and inverter (the tick's last switching period):
   inputs eTem1, eTem2 (the command's torque references less the law state's torque
   estimates), e_phi (flux reference less the master's estimated flux magnitude) and theta_s
   (angle of the master's estimated flux), clipped as the law clips them (dtnc.clip_inputs);
   target the switching state (S_a, S_b, S_c) of the vector DTC chose there; both inverters,
   every tick: 2 x 20 000 samples;
3. shuffled by numpy's default_rng(seed); the first ``--train`` samples train, the next
   ``--test`` are held out; the flux build-up samples (|e_phi| > 3 flux bands, 19 of the
   40 000: the first ticks of the start) are added to the training set ``START_REPEAT`` times,
   because a wrong vector there stalls the machine (seen: a net trained without them
   never magnetised it) while they are 0.05 % of the data;
4. 4-10-10-3 logsig net, Levenberg-Marquardt, ``--iterations`` accepted steps, seed ``--seed``.
   The command prints the vector agreement with DTC on both sets and stores it in the file.

Neural speed controller: data are the fuzzy PI's compiled surface at its 81 x 81 grid points
(normalised error, error change -> torque increment). Why: a neural speed controller in this
line of work replaces a tuned controller by a net trained on its input-output map; training on
the whole map rather than on one route's trajectory covers the entire input square, so the net
never extrapolates, and it keeps the FL's tuning, so the comparison isolates the function
representation. 2-8-1 logsig net, Levenberg-Marquardt.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ev_common.switching import VECTOR_SWITCHES
from ev_common.topics import SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_controllers import dtnc
from ev_controllers.fuzzy import DATA_DIR, data_file, load_surface
from ev_controllers.neural import Mlp, train_lm
from ev_controllers.params import load_inverter_controller_params
from ev_controllers.speed import ANN_SIZES
from ev_rig.analysis import load_run

START_REPEAT = 50
DTNC_DEFAULTS = {'seed': 7, 'train': 4000, 'test': 8000, 'iterations': 100}
ANN_DEFAULTS = {'seed': 3, 'iterations': 200}


def dtnc_dataset(bag_path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs N x 4, targets N x 3, DTC's vector N) from a conventional-DTC bag (recipe 2)."""
    d = load_run(bag_path)
    law = d.metadata.get('rig.inverter_controller', {})
    if law.get('torque_controller') != 'dtc':
        raise ValueError(f'{bag_path}: DTNC trains on conventional DTC runs, this bag ran '
                         f'{law.get("torque_controller")!r}')
    psi_ref = float(law['dtc']['flux_reference_wb'])
    xs, vectors = [], []
    n = d.torque_ref.shape[0]
    for side in SIDES:
        s = d.law_state[side]
        master = s['master'][:n].astype(int)
        front, rear = (WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
        pos = np.where(master == 0, 'front', 'rear')
        psi_a = np.where(pos == 'front', s['psi_alpha_wb_front'][:n], s['psi_alpha_wb_rear'][:n])
        psi_b = np.where(pos == 'front', s['psi_beta_wb_front'][:n], s['psi_beta_wb_rear'][:n])
        psi_mag = np.where(pos == 'front', s['psi_wb_front'][:n], s['psi_wb_rear'][:n])
        xs.append(np.column_stack([d.torque_ref[:, front] - s['torque_n_m_front'][:n],
                                   d.torque_ref[:, rear] - s['torque_n_m_rear'][:n],
                                   psi_ref - psi_mag, np.arctan2(psi_b, psi_a)]))
        vectors.append(s['vector'][:n].astype(int))
    v = np.concatenate(vectors)
    return dtnc.clip_inputs(np.concatenate(xs)), VECTOR_SWITCHES[v].astype(float), v


def vector_agreement(net: Mlp, x: np.ndarray, vectors: np.ndarray) -> float:
    """Fraction of samples where the net's thresholded switching state is DTC's vector's."""
    s = (net.forward(x) > 0.5).astype(int)
    return float(np.mean(np.all(s == VECTOR_SWITCHES[vectors], axis=1)))


def split(n: int, seed: int, n_train: int, n_test: int) -> tuple[np.ndarray, np.ndarray]:
    if n_train + n_test > n:
        raise ValueError(f'dataset has {n} samples, asked for {n_train} + {n_test}')
    order = np.random.default_rng(seed).permutation(n)
    return order[:n_train], order[n_train:n_train + n_test]


def train_dtnc(bag_path: str | Path, seed: int, n_train: int, n_test: int,
               iterations: int) -> tuple[Mlp, float, float]:
    """Recipe 3-4: the trained net and its (train, held-out) agreement with DTC."""
    x, targets, vectors = dtnc_dataset(bag_path)
    tr, te = split(len(x), seed, n_train, n_test)
    start = np.flatnonzero(np.abs(x[:, 2]) > 3 * dtnc.INPUT_SCALE[2])   # 3 flux bands
    tr = np.concatenate([tr, np.repeat(start, START_REPEAT)])
    info = {'start_samples': int(start.size), 'start_repeat': START_REPEAT,
            'dataset': f'{Path(bag_path).name}: ticks x inverters, shuffled with seed',
            'inputs': list(dtnc.INPUT_NAMES), 'n_train': n_train, 'n_test': n_test}
    result = train_lm(x[tr], targets[tr], dtnc.SIZES, dtnc.INPUT_SCALE, seed, iterations, info)
    acc_train = vector_agreement(result.net, x[tr[:n_train]], vectors[tr[:n_train]])
    acc_test = vector_agreement(result.net, x[te], vectors[te])
    net = Mlp(result.net.sizes, result.net.input_scale, result.net.weights, result.net.biases,
              {**result.net.info, 'agreement_train': acc_train, 'agreement_test': acc_test})
    return net, acc_train, acc_test


def speed_ann_dataset() -> tuple[np.ndarray, np.ndarray]:
    """The fuzzy PI's compiled surface at its grid points: (e_n, de_n) -> du_n."""
    p = load_inverter_controller_params()
    surface, _t = load_surface(data_file(p.speed_fl.surface_file), 'fuzzy_pi_speed')
    g = np.linspace(surface.lo, surface.hi, surface.n)
    e, de = np.meshgrid(g, g, indexing='ij')
    return np.column_stack([e.ravel(), de.ravel()]), surface.values.reshape(-1, 1)


def train_speed_ann(seed: int, iterations: int) -> tuple[Mlp, float]:
    """The trained net and its largest absolute error on the surface's grid."""
    x, d = speed_ann_dataset()
    result = train_lm(x, d, ANN_SIZES, np.ones(2), seed, iterations,
                      {'dataset': 'fl_speed_surface.npz grid points'})
    err = float(np.max(np.abs(result.net.forward(x) - d)))
    net = Mlp(result.net.sizes, result.net.input_scale, result.net.weights, result.net.biases,
              {**result.net.info, 'max_abs_error': err})
    return net, err


def make_dtc_bag(path: Path) -> Path:
    """Recipe 1: the conventional DTC + PI run of the paper route in motor_only mechanics."""
    from ev_rig.runner import run
    from ev_rig.scenario import Scenario, resolve
    r = resolve(Scenario(route='paper_route', mechanics='motor_only', torque_controller='dtc',
                         speed_controller='pi'))
    path.parent.mkdir(parents=True, exist_ok=True)
    run(r, path)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.train', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='net', required=True)
    a = sub.add_parser('dtnc', help='the 4-10-10-3 DTNC net from a conventional-DTC bag')
    a.add_argument('--bag', type=Path, help='DTC bag (default: make out/train/... first)')
    for k, v in DTNC_DEFAULTS.items():
        a.add_argument(f'--{k}', type=int, default=v)
    a.add_argument('--out', type=Path, default=DATA_DIR / 'dtnc_weights.npz')
    b = sub.add_parser('speed_ann', help='the 2-8-1 neural speed controller from the FL map')
    for k, v in ANN_DEFAULTS.items():
        b.add_argument(f'--{k}', type=int, default=v)
    b.add_argument('--out', type=Path, default=DATA_DIR / 'ann_speed_weights.npz')
    args = ap.parse_args(argv)
    if args.net == 'dtnc':
        bag = args.bag or Path('out/train/paper_route_motor_only_dtc_pi.mcap')
        if args.bag is None and not bag.exists():
            print(f'making the training bag {bag} (conventional DTC + PI, paper route)')
            make_dtc_bag(bag)
        net, acc_tr, acc_te = train_dtnc(bag, args.seed, args.train, args.test,
                                         args.iterations)
        print(f'DTNC: agreement with DTC {100 * acc_tr:.2f} % (train), '
              f'{100 * acc_te:.2f} % (held out); mse {net.info["mse"]:.4g}')
    else:
        net, err = train_speed_ann(args.seed, args.iterations)
        print(f'ANN speed: largest error on the FL map {err:.4f}; mse {net.info["mse"]:.3g}')
    net.save(args.out)
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

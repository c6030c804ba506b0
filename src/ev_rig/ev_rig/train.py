"""Train the rig's neural controllers by Levenberg-Marquardt (ev_controllers.neural.train_lm)
and write their shipped weights: ``python -m ev_rig.train {dtnc,speed_ann} [options]``.

DTNC (paper 3.1), dataset recipe:
1. two conventional DTC + PI (VMSC) runs of the paper route in motor_only mechanics, recorded
   by the rig (made with the composed runner unless ``--bag`` is given; the graph gives the
   same bags): the four equal motors, and scenario ``hot_rl_motor`` (rotor resistance +30 % on
   rl), where the two motors of the left inverter disagree (eTem1 != eTem2);
2. from each bag, one sample per control tick and inverter (the tick's last switching period):
   inputs eTem1, eTem2 (the command's torque references less the law state's torque
   estimates), e_phi (flux reference less the master's estimated flux magnitude) and theta_s
   (angle of the master's estimated flux), clipped as the law clips them (dtnc.clip_inputs);
   target the switching state (S_a, S_b, S_c) of the vector DTC chose there; both inverters,
   every tick: 2 x 2 x 20 000 samples;
3. shuffled by numpy's default_rng(seed); the first ``--train`` samples train, the next
   ``--test`` are held out; the flux build-up samples (|e_phi| > 3 flux bands, ~40 of the
   80 000: the first ticks of the start) are added to the training set ``START_REPEAT`` times,
   because a wrong vector there stalls the machine (seen: a net trained without them
   never magnetised it) while they are 0.05 % of the data;
4. 4-10-10-3 logsig net, Levenberg-Marquardt, ``--iterations`` accepted steps, seed ``--seed``.
   The command prints the vector agreement with DTC on both sets, on the held-out samples of
   unequal motors, the share of samples whose two torque errors differ, and the *lookup
   bound*: the held-out agreement of the best binned majority-vote table on the same inputs
   (:func:`lookup_bound`), what a memoryless map of these inputs reaches without a net. All of
   it is stored in the weights file.

Neural speed controller: data are the fuzzy PI's compiled surface at its 81 x 81 grid points
(normalised error, error change -> torque increment). Why: a neural speed controller in this
line of work replaces a tuned controller by a net trained on its input-output map; training on
the whole map rather than on one route's trajectory covers the entire input square, so the net
never extrapolates, and it keeps the FL's tuning, so the comparison isolates the function
representation. 2-8-1 logsig net, Levenberg-Marquardt.
"""
from __future__ import annotations

import argparse
import math
import os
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
DTNC_DEFAULTS = {'seed': 7, 'train': 8000, 'test': 16000, 'iterations': 100}
#: The training runs (recipe 1): scenario name ('' for the equal-motor paper route).
DTNC_RUNS = ('', 'hot_rl_motor')
#: Bin widths of the lookup tables tried by lookup_bound: (torque errors N m, flux error Wb,
#: flux angle rad); the inputs are clipped as the law clips them (+/- 5 bands).
LOOKUP_BINS = ((0.25, 0.0025, math.pi / 36), (0.5, 0.005, math.pi / 18),
               (1.0, 0.005, math.pi / 18), (1.0, 0.01, math.pi / 30), (2.0, 0.01, math.pi / 12))
ANN_DEFAULTS = {'seed': 3, 'iterations': 200}


def dtnc_datasets(bag_paths) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`dtnc_dataset` of several bags joined, and each sample's bag index."""
    parts = [dtnc_dataset(b) for b in bag_paths]
    group = np.concatenate([np.full(len(p[0]), i) for i, p in enumerate(parts)])
    return (*(np.concatenate([p[k] for p in parts]) for k in range(3)), group)


def lookup_bound(x_train: np.ndarray, v_train: np.ndarray, x_test: np.ndarray,
                 v_test: np.ndarray, bins=LOOKUP_BINS) -> tuple[float, tuple]:
    """(held-out agreement, bin widths) of the best binned majority-vote table: each cell of
    a grid over (eTem1, eTem2, e_phi, theta_s) predicts the vector DTC chose most often in it
    in the training samples (cells never seen: the overall most frequent vector). The widths
    are chosen on a validation split of the training samples (its last quarter), then the
    table is rebuilt on all of them and scored on the held-out samples."""
    def score(xa, va, xb, vb, widths):
        w = np.array([widths[0], widths[0], widths[1], widths[2]])
        ka = [tuple(r) for r in np.floor(xa / w).astype(np.int64)]
        kb = [tuple(r) for r in np.floor(xb / w).astype(np.int64)]
        counts: dict = {}
        for k, v in zip(ka, va):
            counts.setdefault(k, np.zeros(8, dtype=np.int64))[v] += 1
        fallback = int(np.bincount(va, minlength=8).argmax())
        pred = np.array([int(counts[k].argmax()) if k in counts else fallback for k in kb])
        return float(np.mean(pred == vb))
    n_fit = len(x_train) * 3 // 4
    best = max(bins, key=lambda b: score(x_train[:n_fit], v_train[:n_fit], x_train[n_fit:],
                                         v_train[n_fit:], b))
    return score(x_train, v_train, x_test, v_test, best), best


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


def train_dtnc(bag_paths, seed: int, n_train: int, n_test: int,
               iterations: int) -> tuple[Mlp, float, float]:
    """Recipe 3-4: the trained net and its (train, held-out) agreement with DTC; the net's
    ``info`` holds the figures of recipe 4."""
    bag_paths = [bag_paths] if isinstance(bag_paths, (str, Path)) else list(bag_paths)
    x, targets, vectors, group = dtnc_datasets(bag_paths)
    tr, te = split(len(x), seed, n_train, n_test)
    start = np.flatnonzero(np.abs(x[:, 2]) > 3 * dtnc.INPUT_SCALE[2])   # 3 flux bands
    tr = np.concatenate([tr, np.repeat(start, START_REPEAT)])
    band = 0.5
    unequal = x[:, 0] != x[:, 1]
    info = {'start_samples': int(start.size), 'start_repeat': START_REPEAT,
            'dataset': ' + '.join(Path(b).name for b in bag_paths)
            + ': ticks x inverters, shuffled with seed',
            'inputs': list(dtnc.INPUT_NAMES), 'n_train': n_train, 'n_test': n_test,
            'share_etem1_ne_etem2': float(np.mean(unequal)),
            'share_etem_differ_beyond_band': float(np.mean(np.abs(x[:, 0] - x[:, 1]) > band))}
    result = train_lm(x[tr], targets[tr], dtnc.SIZES, dtnc.INPUT_SCALE, seed, iterations, info)
    acc_train = vector_agreement(result.net, x[tr[:n_train]], vectors[tr[:n_train]])
    acc_test = vector_agreement(result.net, x[te], vectors[te])
    te_unequal = te[unequal[te]]
    acc_unequal = (vector_agreement(result.net, x[te_unequal], vectors[te_unequal])
                   if te_unequal.size else float('nan'))
    bound, widths = lookup_bound(x[tr[:n_train]], vectors[tr[:n_train]], x[te], vectors[te])
    net = Mlp(result.net.sizes, result.net.input_scale, result.net.weights, result.net.biases,
              {**result.net.info, 'agreement_train': acc_train, 'agreement_test': acc_test,
               'agreement_test_unequal_motors': acc_unequal, 'lookup_bound_test': bound,
               'lookup_bin_widths': list(widths)})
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


def _made_of(bag: Path, r) -> bool:
    """Whether ``bag`` holds a finished run of resolved scenario ``r`` (its metadata)."""
    from ev_common.bag import BagError, read_metadata, recording_problems
    try:
        meta = read_metadata(bag)
    except BagError:
        return False
    return (not recording_problems(meta)
            and all(meta.get(k) == v for k, v in r.metadata().items()))


def make_dtc_bags(folder: Path) -> list[Path]:
    """Recipe 1: the conventional DTC + PI runs of the paper route in motor_only mechanics,
    with equal motors and with scenario hot_rl_motor (VMSC, the default master strategy), the
    driver's reference every tick (overlay reference_per_tick.plant.yaml)."""
    from ev_rig.runner import run
    from ev_rig.scenario import Scenario, default_bag_path, load_scenario, resolve
    folder.mkdir(parents=True, exist_ok=True)
    bags = []
    from ev_plant.params import default_plant_params_file
    per_tick = str(default_plant_params_file().with_name('reference_per_tick.plant.yaml'))
    for name in DTNC_RUNS:
        base = load_scenario(name) if name else Scenario(route='paper_route',
                                                         mechanics='motor_only')
        # the references every tick (the overlay reference_per_tick.plant.yaml): the data the
        # shipped weights were trained on
        files = base.plant_params_file or str(default_plant_params_file())
        base = base.replace(plant_params_file=os.pathsep.join([files, per_tick]))
        r = resolve(base.replace(torque_controller='dtc', speed_controller='pi',
                                 master_strategy='vmsc'))
        bag = default_bag_path(r, folder)
        # a bag left by an earlier run is reused only if it was made of this very scenario
        # (same parameters, same contract), never a stale one
        if not bag.exists() or not _made_of(bag, r):
            print(f'making the training bag {bag}', flush=True)
            run(r, bag, progress=False)
        bags.append(bag)
    return bags


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.train', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='net', required=True)
    a = sub.add_parser('dtnc', help='the 4-10-10-3 DTNC net from a conventional-DTC bag')
    a.add_argument('--bag', type=Path, action='append',
                   help='a DTC bag, repeatable (default: recipe 1, made in out/train/)')
    for k, v in DTNC_DEFAULTS.items():
        a.add_argument(f'--{k}', type=int, default=v)
    a.add_argument('--out', type=Path, default=DATA_DIR / 'dtnc_weights.npz')
    b = sub.add_parser('speed_ann', help='the 2-8-1 neural speed controller from the FL map')
    for k, v in ANN_DEFAULTS.items():
        b.add_argument(f'--{k}', type=int, default=v)
    b.add_argument('--out', type=Path, default=DATA_DIR / 'ann_speed_weights.npz')
    args = ap.parse_args(argv)
    if args.net == 'dtnc':
        bags = args.bag or make_dtc_bags(Path('out/train'))
        net, acc_tr, acc_te = train_dtnc(bags, args.seed, args.train, args.test,
                                         args.iterations)
        i = net.info
        print(f'DTNC: agreement with DTC {100 * acc_tr:.2f} % (train), '
              f'{100 * acc_te:.2f} % (held out), '
              f'{100 * i["agreement_test_unequal_motors"]:.2f} % (held out, unequal motors); '
              f'lookup bound {100 * i["lookup_bound_test"]:.2f} % (bins '
              f'{i["lookup_bin_widths"]}); samples with eTem1 != eTem2 '
              f'{100 * i["share_etem1_ne_etem2"]:.1f} % ('
              f'{100 * i["share_etem_differ_beyond_band"]:.1f} % beyond the band); '
              f'mse {i["mse"]:.4g}')
    else:
        net, err = train_speed_ann(args.seed, args.iterations)
        print(f'ANN speed: largest error on the FL map {err:.4f}; mse {net.info["mse"]:.3g}')
    net.save(args.out)
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

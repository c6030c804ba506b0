"""Train the rig's neural controllers by Levenberg-Marquardt (ev_controllers.neural.train_lm)
and write their shipped weights: ``python -m ev_rig.train {dtnc,speed_ann} [options]``.

DTNC (paper 3.1), dataset recipe:
1. conventional DTC + PI (VMSC) runs, recorded by the rig on this topic contract (made with the
   composed runner unless ``--bag`` is given; the graph gives the same messages), of three
   kinds (:data:`DTNC_RUNS`): ``motor_only`` (the paper route, four equal motors),
   ``vehicle`` (the paper route in vehicle mechanics: tyres, load transfer, front and rear
   wheels slipping apart) and ``unequal`` (scenario hot_rl_motor, rotor resistance +30 % on
   rl; scenario ice_patch_fl, the fl wheel on ice for 1 s; the first 60 s of scenario
   worn_tyre_rr, the rr tyre 2 % smaller), where the two motors of an inverter disagree;
2. from each bag, one sample per control tick and inverter (the tick's last switching period):
   inputs eTem1, eTem2 (the command's torque references less the law state's torque
   estimates), e_phi (flux reference less the master's estimated flux magnitude) and theta_s
   (angle of the master's estimated flux); target the switching state (S_a, S_b, S_c) of the
   vector DTC chose there; both inverters, every tick;
3. shuffled by numpy's default_rng(seed); the first ``--train`` samples train, the next
   ``--test`` are held out. The input scaling comes from the training samples' error
   distribution (:func:`input_clips`): each error's clip is the 99th percentile of its
   magnitude (the torque errors pooled), its scale a third of that; the inputs are clipped as
   the law clips them (dtnc.clip_inputs). The flux build-up samples (|e_phi| > 3 flux bands
   with an active vector: the first ticks of each start, magnetising the machine) are added
   to the training set ``START_REPEAT`` times, because a wrong vector there stalls the
   machine (seen: a net trained without them never magnetised it) while they are a tenth of a
   per cent of the data;
4. 4-10-10-3 logsig net, Levenberg-Marquardt, ``--iterations`` accepted steps, seed ``--seed``.
   The command prints, on all held-out samples and on those of each kind, the vector
   agreement with DTC and the *lookup bound*: the held-out agreement of the best binned
   majority-vote table on the same inputs (:func:`lookup_bound`), what a memoryless map of
   these inputs reaches without a net; and the share of samples whose two torque inputs
   differ (what distinguishes the two motors). All of it is stored in the weights file, with
   the topic contract the data was recorded on.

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
import sys
from pathlib import Path

import numpy as np

from ev_common.switching import VECTOR_SWITCHES
from ev_common.topics import CONTRACT_VERSION, SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_controllers import dtnc
from ev_controllers.fuzzy import DATA_DIR, data_file, load_surface
from ev_controllers.neural import Mlp, train_lm
from ev_controllers.params import load_inverter_controller_params
from ev_controllers.speed import ANN_SIZES
from ev_rig.analysis.metrics import load_run

START_REPEAT = 10
DTNC_DEFAULTS = {'seed': 7, 'train': 8000, 'test': 16000, 'iterations': 100}
#: The training runs (recipe 1): (kind, scenario name or '' for the paper route, mechanics
#: for the paper route, duration in s or None for the whole route).
DTNC_RUNS = (('motor_only', '', 'motor_only', None), ('vehicle', '', 'vehicle', None),
             ('unequal', 'hot_rl_motor', None, None), ('unequal', 'ice_patch_fl', None, None),
             ('unequal', 'worn_tyre_rr', None, 60.0))
DTNC_KINDS = ('motor_only', 'vehicle', 'unequal')
#: The input scaling (recipe 3): clip at this quantile of each error's magnitude, scale a
#: third of the clip.
CLIP_QUANTILE = 0.99
CLIP_SCALES = 3.0
#: Bin widths of the lookup tables tried by lookup_bound, as fractions of each input's clip
#: (torque errors, flux error) and the flux angle's bin (rad).
LOOKUP_BINS = ((0.02, 0.05, math.pi / 36), (0.05, 0.05, math.pi / 18),
               (0.05, 0.1, math.pi / 18), (0.1, 0.1, math.pi / 30), (0.2, 0.2, math.pi / 12))
ANN_DEFAULTS = {'seed': 3, 'iterations': 200}


def dtnc_datasets(bag_paths) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`dtnc_dataset` of several bags joined, and each sample's bag index."""
    parts = [dtnc_dataset(b) for b in bag_paths]
    group = np.concatenate([np.full(len(p[0]), i) for i, p in enumerate(parts)])
    return (*(np.concatenate([p[k] for p in parts]) for k in range(3)), group)


def _dtc_section(bag: Path) -> dict:
    """The ``dtc`` parameters a bag was recorded with (flux reference, bands)."""
    from ev_common.bag import read_metadata
    from ev_common.config import safe_load
    return safe_load(read_metadata(bag)['rig.inverter_controller']['yaml'])['dtc']


def input_clips(x: np.ndarray, flux_reference_wb: float) -> np.ndarray:
    """Recipe 3: the clips of eTem1, eTem2 (the same: the torque errors pooled) and e_phi,
    the CLIP_QUANTILE of their magnitudes in the (unclipped) samples ``x`` of a magnetised
    machine (the regulated flux above half its reference, as the analysis counts ripple: a
    machine at rest or being magnetised has a flux error of the order of the reference, which
    the clip leaves to the flux build-up samples)."""
    magnetised = flux_reference_wb - x[:, 2] > 0.5 * flux_reference_wb
    torque = float(np.quantile(np.abs(x[magnetised, :2]), CLIP_QUANTILE))
    flux = float(np.quantile(np.abs(x[magnetised, 2]), CLIP_QUANTILE))
    return np.array([torque, torque, flux])


def input_scale(clip: np.ndarray) -> np.ndarray:
    """The net's input scales for clips ``clip``: a third of each, and pi for the angle."""
    return np.append(np.asarray(clip, dtype=float) / CLIP_SCALES, math.pi)


def lookup_bound(x_train: np.ndarray, v_train: np.ndarray, x_test: np.ndarray,
                 v_test: np.ndarray, clip: np.ndarray, bins=LOOKUP_BINS) -> tuple[float, tuple]:
    """(held-out agreement, bin widths) of the best binned majority-vote table: each cell of
    a grid over (eTem1, eTem2, e_phi, theta_s), bins as fractions of the clips ``clip``,
    predicts the vector DTC chose most often in it in the training samples (cells never seen:
    the overall most frequent vector). The widths are chosen on a validation split of the
    training samples (its last quarter), then the table is rebuilt on all of them and scored
    on the held-out samples."""
    def score(xa, va, xb, vb, widths):
        w = np.array([widths[0] * clip[0], widths[0] * clip[1], widths[1] * clip[2],
                      widths[2]])
        ka = [tuple(r) for r in np.floor(xa / w).astype(np.int64)]
        kb = [tuple(r) for r in np.floor(xb / w).astype(np.int64)]
        counts: dict = {}
        for k, v in zip(ka, va):
            counts.setdefault(k, np.zeros(8, dtype=np.int64))[v] += 1
        fallback = int(np.bincount(va, minlength=8).argmax())
        pred = np.array([int(counts[k].argmax()) if k in counts else fallback for k in kb])
        return float(np.mean(pred == vb)) if len(vb) else float('nan')
    n_fit = len(x_train) * 3 // 4
    best = max(bins, key=lambda b: score(x_train[:n_fit], v_train[:n_fit], x_train[n_fit:],
                                         v_train[n_fit:], b))
    return score(x_train, v_train, x_test, v_test, best), best


def dtnc_dataset(bag_path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs N x 4, unclipped; targets N x 3, DTC's vector N) from a conventional-DTC bag
    (recipe 2)."""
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
    return np.concatenate(xs), VECTOR_SWITCHES[v].astype(float), v


def vector_agreement(net: Mlp, x: np.ndarray, vectors: np.ndarray) -> float:
    """Fraction of samples (inputs clipped as the law clips them) where the net's thresholded
    switching state is DTC's vector's; NaN for no sample."""
    if len(x) == 0:
        return float('nan')
    s = (net.forward(x) > 0.5).astype(int)
    return float(np.mean(np.all(s == VECTOR_SWITCHES[vectors], axis=1)))


def split(n: int, seed: int, n_train: int, n_test: int) -> tuple[np.ndarray, np.ndarray]:
    if n_train + n_test > n:
        raise ValueError(f'dataset has {n} samples, asked for {n_train} + {n_test}')
    order = np.random.default_rng(seed).permutation(n)
    return order[:n_train], order[n_train:n_train + n_test]


def train_dtnc(bags, seed: int, n_train: int, n_test: int,
               iterations: int) -> tuple[Mlp, float, float]:
    """Recipe 3-4 on ``bags``, a mapping kind -> bag paths (:func:`make_dtc_bags`; a path or a
    list of paths is one kind, ``given``): the trained net and its (train, held-out)
    agreement with DTC; the net's ``info`` holds the figures of recipe 4."""
    if isinstance(bags, (str, Path)):
        bags = [bags]
    if not isinstance(bags, dict):
        bags = {'given': list(bags)}
    paths = [Path(b) for kind_bags in bags.values() for b in kind_bags]
    kinds = [kind for kind, kind_bags in bags.items() for _b in kind_bags]
    x_raw, targets, vectors, group = dtnc_datasets(paths)
    kind_of = np.array(kinds)[group]
    tr, te = split(len(x_raw), seed, n_train, n_test)
    dtc = _dtc_section(paths[0])
    clip = input_clips(x_raw[tr], float(dtc['flux_reference_wb']))
    x = dtnc.clip_inputs(x_raw, clip)
    building = ((np.abs(x_raw[:, 2]) > 3 * float(dtc['flux_band_wb']))
                & (vectors != 0) & (vectors != 7))
    start = np.flatnonzero(building)
    tr = np.concatenate([tr, np.repeat(start, START_REPEAT)])
    band = float(dtc['torque_band_n_m'])
    info = {'start_samples': int(start.size), 'start_repeat': START_REPEAT,
            'contract_version': CONTRACT_VERSION, 'input_clip': clip.tolist(),
            'clip_quantile': CLIP_QUANTILE,
            'dataset': ' + '.join(f'{k}: {p.name}' for k, p in zip(kinds, paths))
            + '; ticks x inverters, shuffled with seed',
            'inputs': list(dtnc.INPUT_NAMES), 'n_train': n_train, 'n_test': n_test}
    result = train_lm(x[tr], targets[tr], dtnc.SIZES, input_scale(clip), seed, iterations,
                      info)
    acc_train = vector_agreement(result.net, x[tr[:n_train]], vectors[tr[:n_train]])
    acc_test = vector_agreement(result.net, x[te], vectors[te])
    fit = tr[:n_train]
    bound, widths = lookup_bound(x[fit], vectors[fit], x[te], vectors[te], clip)
    figures = {'agreement_train': acc_train, 'agreement_test': acc_test,
               'lookup_bound_test': bound, 'lookup_bin_widths': list(widths)}
    for kind in dict.fromkeys(kinds):
        held = te[kind_of[te] == kind]
        figures[f'agreement_test_{kind}'] = vector_agreement(result.net, x[held], vectors[held])
        figures[f'lookup_bound_test_{kind}'] = lookup_bound(x[fit], vectors[fit], x[held],
                                                            vectors[held], clip, (widths,))[0]
        figures[f'n_test_{kind}'] = int(held.size)
        mine = kind_of == kind
        # what distinguishes the two motors: clipped inputs that differ (beyond the band)
        figures[f'share_etem1_ne_etem2_{kind}'] = float(np.mean(x[mine, 0] != x[mine, 1]))
        figures[f'share_etem_differ_beyond_band_{kind}'] = float(
            np.mean(np.abs(x[mine, 0] - x[mine, 1]) > band))
    figures['share_etem1_ne_etem2'] = float(np.mean(x[:, 0] != x[:, 1]))
    figures['share_etem_differ_beyond_band'] = float(np.mean(np.abs(x[:, 0] - x[:, 1]) > band))
    net = Mlp(result.net.sizes, result.net.input_scale, result.net.weights, result.net.biases,
              {**result.net.info, **figures})
    return net, acc_train, acc_test


def dtnc_report(i: dict) -> str:
    """The figures of recipe 4 (a weights file's ``info``) as a table."""
    kinds = [k[len('n_test_'):] for k in i if k.startswith('n_test_')]
    lines = [f'DTNC: input clips {i["input_clip"][0]:.3g} N m (torque errors), '
             f'{i["input_clip"][2]:.3g} Wb (flux error); mse {i["mse"]:.4g}; agreement with '
             f'DTC {100 * i["agreement_train"]:.2f} % on the training samples',
             '| held out | samples | agreement with DTC | lookup bound | net / bound '
             '| eTem1 != eTem2 (beyond the band) |', '|---|---:|---:|---:|---:|---:|']
    rows = [('all', i['n_test'], i['agreement_test'], i['lookup_bound_test'],
             i['share_etem1_ne_etem2'], i['share_etem_differ_beyond_band'])]
    rows += [(k, i[f'n_test_{k}'], i[f'agreement_test_{k}'], i[f'lookup_bound_test_{k}'],
              i[f'share_etem1_ne_etem2_{k}'], i[f'share_etem_differ_beyond_band_{k}'])
             for k in kinds]
    for name, n, acc, bound, ne, beyond in rows:
        lines.append(f'| {name} | {n} | {100 * acc:.1f} % | {100 * bound:.1f} % | '
                     f'{acc / bound:.2f} | {100 * ne:.1f} % ({100 * beyond:.1f} %) |')
    return '\n'.join(lines)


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


def make_dtc_bags(folder: Path) -> dict[str, list[Path]]:
    """Recipe 1: the conventional DTC + PI runs of :data:`DTNC_RUNS` (VMSC, the default
    master strategy), by kind."""
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, default_bag_path, load_scenario, resolve
    folder.mkdir(parents=True, exist_ok=True)
    bags: dict[str, list[Path]] = {kind: [] for kind in DTNC_KINDS}
    for kind, name, mechanics, duration in DTNC_RUNS:
        base = load_scenario(name) if name else Scenario(route='paper_route',
                                                         mechanics=mechanics)
        if duration is not None:
            base = base.replace(duration_s=duration)
        r = resolve(base.replace(torque_controller='dtc', speed_controller='pi',
                                 master_strategy='vmsc', recording='ticks'))
        bag = default_bag_path(r, folder)
        # a bag left by an earlier run is reused only if it was made of this very scenario
        # (same parameters, same contract), never a stale one
        if not bag.exists() or not _made_of(bag, r):
            print(f'making the training bag {bag}', flush=True)
            run(r, bag, progress=False)
        bags[kind].append(bag)
    return bags


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.train', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='net', required=True)
    a = sub.add_parser('dtnc', help='the 4-10-10-3 DTNC net from a conventional-DTC bag')
    a.add_argument('--bag', type=Path, action='append',
                   help='a DTC bag, repeatable (default: recipe 1, made in out/train/ or '
                        'taken from there when made of the same scenarios)')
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
        print(dtnc_report(net.info))
    else:
        net, err = train_speed_ann(args.seed, args.iterations)
        print(f'ANN speed: largest error on the FL map {err:.4f}; mse {net.info["mse"]:.3g}')
    net.save(args.out)
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

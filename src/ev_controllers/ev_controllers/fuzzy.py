"""The rig's Mamdani fuzzy regulators: defined with scikit-fuzzy, compiled to control surfaces.

scikit-fuzzy's control system evaluates one point in about 1.3 ms (measured here), 26 times a
20 kHz switching period, so no fuzzy stage runs through it inside the loop. Each stage is
*defined* here with scikit-fuzzy (membership functions, rules, min-max inference, centroid
defuzzification) and *compiled* to what the kernel evaluates:

1. **DTFC torque combiner** (paper 3.2, Figs 5-6, Table 1). Inputs eTem1, eTem2 = T* - T of the
   front and rear motor (N m), sets N (trapezoid), Z (triangle), P (trapezoid) with breakpoints
   0, +/- ``z`` (:data:`TORQUE_Z_N_M`); output e_T on [-1, 1], sets N, Z, P (triangles).
   The sets of an input are a Ruspini partition and are flat beyond +/- z, so the output is
   constant outside [-2z, 2z]^2 per quadrant: the compiled form is a surface on a regular grid
   of that square (bilinear interpolation, inputs clamped to it, which is exact).
2. **DTFC vector selector**. Inputs e_phi (Wb; sets N, P), e_T (sets N, Z, P), the master's
   flux sector 1..6 (crisp, as in the paper); output the voltage vector, a discrete choice: the
   vector of the rule with the highest firing strength (min of the antecedents) wins, ties to
   the first rule in the order flux N, P and torque N, Z, P. The rules are the switching table
   (ev_controllers.dtc.SWITCHING_TABLE). Because the firing strength is a min of one-input
   memberships and the sector is crisp, the winner is (argmax over the flux sets, argmax over
   the torque sets): the compiled form is exact, two thresholds on e_T and one on e_phi where
   the memberships cross, found by bisection on scikit-fuzzy's own membership functions.
3. **Fuzzy PI speed controller** (Table 3's FL). Inputs the speed error and its change per
   tick, normalised to [-1, 1] (five sets NB NS Z PS PB, triangles with saturating ends),
   output the normalised torque increment (five triangles), MacVicar-Whelan rules
   (out = e + de on the set index, clipped), centroid; compiled like stage 1 on [-1, 1]^2.

The breakpoints are a documented choice (the paper gives none): see docs/controllers.md. The
compiled surfaces ship as ``data/*.npz``; ``python -m ev_controllers.fuzzy`` rebuilds them, and
tests compare the shipped files and random points against scikit-fuzzy.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from ev_common.jit import jit

DATA_DIR = Path(__file__).resolve().parent / 'data'

#: Stage 1: the Z set of a torque error is the triangle (-z, 0, z). z is twice the paper's
#: hysteresis half band (0.5 N m), so that Z covers the band in which conventional DTC holds.
TORQUE_Z_N_M = 1.0
#: Stage 1 output sets on [-1, 1]: N (-1, -1, 0), Z (-Z_OUT, 0, Z_OUT), P (0, 1, 1). A narrow Z
#: makes the combined error leave Z as soon as one motor's error leaves Z.
Z_OUT = 0.5
#: Stage 2 torque sets on e_T: Z is flat on |e_T| <= 0.15 and ends at 0.35, N and P the
#: complements (trapezoids): they cross at +/- 0.25, i.e. for equal motor errors at about
#: 0.4 N m, close to the paper's 0.5 N m band (docs/controllers.md).
T2_CORE, T2_EDGE = 0.15, 0.35
#: Stage 2 flux sets on e_phi (Wb): N and P trapezoids crossing at 0, ramps over +/- this.
FLUX_RAMP_WB = 0.01
FLUX_UNIVERSE_WB = 0.2
#: Paper Table 1 as printed (rows eTem2, columns eTem1), and its symmetric form (the two
#: conflicting cells (P, N) and (N, P) both give Z), which conventional DTC here uses.
RULES_PAPER = {('P', 'P'): 'P', ('Z', 'P'): 'P', ('N', 'P'): 'Z',
               ('P', 'Z'): 'P', ('Z', 'Z'): 'Z', ('N', 'Z'): 'N',
               ('P', 'N'): 'N', ('Z', 'N'): 'N', ('N', 'N'): 'N'}    # (eTem1, eTem2) -> e_T
RULES_SYMMETRIC = {**RULES_PAPER, ('P', 'N'): 'Z'}
RULE_SETS = {'paper': RULES_PAPER, 'symmetric': RULES_SYMMETRIC}
SPEED_SETS = ('NB', 'NS', 'Z', 'PS', 'PB')
#: Grid points per axis of the compiled surfaces.
GRID_N = 81


class SurfaceError(ValueError):
    """A compiled fuzzy surface file is missing, unreadable or of the wrong shape."""


def _skfuzzy():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl
    return fuzz, ctrl


# --- stage 1: the torque combiner -----------------------------------------------------------
def torque_combiner_system(rules: str = 'paper'):
    """(ControlSystemSimulation, u) of stage 1 with the rule set ``rules`` (paper|symmetric)."""
    fuzz, ctrl = _skfuzzy()
    if rules not in RULE_SETS:
        raise ValueError(f'rules must be one of {sorted(RULE_SETS)}, got {rules!r}')
    z = TORQUE_Z_N_M
    u = np.linspace(-2 * z, 2 * z, 401)
    e1 = ctrl.Antecedent(u, 'e_tem1')
    e2 = ctrl.Antecedent(u, 'e_tem2')
    for var in (e1, e2):
        var['N'] = fuzz.trapmf(u, [-2 * z, -2 * z, -z, 0.0])
        var['Z'] = fuzz.trimf(u, [-z, 0.0, z])
        var['P'] = fuzz.trapmf(u, [0.0, z, 2 * z, 2 * z])
    out = ctrl.Consequent(np.linspace(-1.0, 1.0, 801), 'e_t', defuzzify_method='centroid')
    out['N'] = fuzz.trimf(out.universe, [-1.0, -1.0, 0.0])
    out['Z'] = fuzz.trimf(out.universe, [-Z_OUT, 0.0, Z_OUT])
    out['P'] = fuzz.trimf(out.universe, [0.0, 1.0, 1.0])
    system = ctrl.ControlSystem([ctrl.Rule(e1[a] & e2[b], out[c])
                                 for (a, b), c in RULE_SETS[rules].items()])
    return ctrl.ControlSystemSimulation(system, clip_to_bounds=True), u


def evaluate_torque_combiner(sim, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """scikit-fuzzy's own output of stage 1 at the points (e1, e2) (vectorised)."""
    sim.input['e_tem1'] = np.asarray(e1, dtype=float)
    sim.input['e_tem2'] = np.asarray(e2, dtype=float)
    sim.compute()
    return np.asarray(sim.output['e_t'], dtype=float)


# --- stage 2: the vector selector -----------------------------------------------------------
def selector_memberships():
    """Membership functions of stage 2 as scikit-fuzzy arrays: {input: (universe, {set: mf})}."""
    fuzz, _ctrl = _skfuzzy()
    ut = np.linspace(-1.0, 1.0, 2001)
    uf = np.linspace(-FLUX_UNIVERSE_WB, FLUX_UNIVERSE_WB, 2001)
    c, e, r, big = T2_CORE, T2_EDGE, FLUX_RAMP_WB, FLUX_UNIVERSE_WB
    return {
        'e_t': (ut, {'N': fuzz.trapmf(ut, [-1.0, -1.0, -e, -c]),
                     'Z': fuzz.trapmf(ut, [-e, -c, c, e]),
                     'P': fuzz.trapmf(ut, [c, e, 1.0, 1.0])}),
        'e_phi': (uf, {'N': fuzz.trapmf(uf, [-big, -big, -r, r]),
                       'P': fuzz.trapmf(uf, [-r, r, big, big])}),
    }


def membership(var: str, name: str, x: np.ndarray) -> np.ndarray:
    """Degree of ``x`` in set ``name`` of stage-2 input ``var`` (scikit-fuzzy interpolation;
    inputs clipped to the universe, where the outer sets are flat)."""
    fuzz, _ctrl = _skfuzzy()
    u, sets = selector_memberships()[var]
    return fuzz.interp_membership(u, sets[name], np.clip(x, u[0], u[-1]))


def _crossing(var: str, lo_set: str, hi_set: str, a: float, b: float) -> float:
    """x in [a, b] where set ``hi_set`` overtakes ``lo_set`` (bisection to 1e-12)."""
    def d(x):
        return float(membership(var, hi_set, np.array([x]))[0]
                     - membership(var, lo_set, np.array([x]))[0])
    if not (d(a) < 0.0 < d(b)):
        raise ValueError(f'no crossing of {lo_set} and {hi_set} of {var} in [{a}, {b}]')
    for _ in range(200):
        m = 0.5 * (a + b)
        if d(m) > 0.0:
            b = m
        else:
            a = m
        if b - a < 1e-12:
            break
    return 0.5 * (a + b)


def selector_thresholds() -> tuple[float, float, float]:
    """(t_lo, t_hi, phi_0): torque state -1 for e_T <= t_lo, +1 for e_T > t_hi, else 0; flux
    increase for e_phi > phi_0: where the stage-2 memberships cross (module docstring)."""
    return (_crossing('e_t', 'N', 'Z', -1.0, 0.0), _crossing('e_t', 'Z', 'P', 0.0, 1.0),
            _crossing('e_phi', 'N', 'P', -FLUX_UNIVERSE_WB, FLUX_UNIVERSE_WB))


def selector_by_rules(e_phi: float, e_t: float, sector: int) -> int:
    """Stage 2 by direct max-firing inference over all 6 rules of the sector (the reference
    the compiled thresholds are tested against): the vector of the strongest rule."""
    from ev_controllers.dtc import SWITCHING_TABLE
    best, best_vec = -1.0, -1
    for f, flux_set in enumerate(('N', 'P')):
        mu_f = float(membership('e_phi', flux_set, np.array([e_phi]))[0])
        for t, torque_set in enumerate(('N', 'Z', 'P')):
            strength = min(mu_f, float(membership('e_t', torque_set, np.array([e_t]))[0]))
            if strength > best:
                best, best_vec = strength, int(SWITCHING_TABLE[f, t, sector - 1])
    return best_vec


# --- stage 3: fuzzy PI speed controller -------------------------------------------------------
def speed_system():
    """(ControlSystemSimulation, u) of the fuzzy PI speed controller on normalised inputs."""
    fuzz, ctrl = _skfuzzy()
    u = np.linspace(-1.0, 1.0, 401)
    e = ctrl.Antecedent(u, 'e')
    de = ctrl.Antecedent(u, 'de')
    out = ctrl.Consequent(np.linspace(-1.0, 1.0, 801), 'du', defuzzify_method='centroid')
    centres = np.linspace(-1.0, 1.0, 5)
    for var in (e, de, out):
        for i, name in enumerate(SPEED_SETS):
            c = centres[i]
            var[name] = fuzz.trimf(var.universe, [max(c - 0.5, -1.0), c, min(c + 0.5, 1.0)])
    for var in (e, de):      # inputs: the outer sets saturate beyond their centre
        var['NB'] = fuzz.trapmf(u, [-1.0, -1.0, -1.0, -0.5])
        var['PB'] = fuzz.trapmf(u, [0.5, 1.0, 1.0, 1.0])
    rules = [ctrl.Rule(e[a] & de[b], out[SPEED_SETS[min(max(i + j - 2, 0), 4)]])
             for i, a in enumerate(SPEED_SETS) for j, b in enumerate(SPEED_SETS)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), clip_to_bounds=True), u


def evaluate_speed(sim, e: np.ndarray, de: np.ndarray) -> np.ndarray:
    sim.input['e'] = np.asarray(e, dtype=float)
    sim.input['de'] = np.asarray(de, dtype=float)
    sim.compute()
    return np.asarray(sim.output['du'], dtype=float)


# --- compiled surfaces ----------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Surface:
    """A compiled two-input stage: ``values[i, j]`` at (x[i], y[j]) of a regular grid on
    [lo, hi]^2; bilinear in between, clamped outside. ``info`` records how it was built."""

    lo: float
    hi: float
    values: np.ndarray
    info: dict

    @property
    def n(self) -> int:
        return self.values.shape[0]

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear interpolation (vectorised) by the kernel's own :func:`bilinear_flat`."""
        flat = np.ascontiguousarray(self.values.ravel())
        return np.vectorize(lambda a, b: bilinear_flat(flat, 0, self.n, self.lo, self.hi,
                                                       float(a), float(b)))(x, y)


@jit
def bilinear_flat(table, off, n, lo, hi, x, y):
    """Bilinear interpolation on the regular n x n grid stored row-major at ``table[off:]``
    over [lo, hi]^2, inputs clamped: f = (1-a)(1-b) v00 + a(1-b) v10 + (1-a) b v01 + a b v11.
    The one implementation: the DTFC kernel law, the FL speed loop and the tests call it."""
    step = (hi - lo) / (n - 1)
    fx = (min(max(x, lo), hi) - lo) / step
    fy = (min(max(y, lo), hi) - lo) / step
    i = min(int(fx), n - 2)
    j = min(int(fy), n - 2)
    a = fx - i
    b = fy - j
    k = off + i * n + j
    return ((1.0 - a) * (1.0 - b) * table[k] + a * (1.0 - b) * table[k + n]
            + (1.0 - a) * b * table[k + 1] + a * b * table[k + n + 1])


def _grid_surface(evaluate, lo: float, hi: float, n: int) -> np.ndarray:
    g = np.linspace(lo, hi, n)
    x, y = np.meshgrid(g, g, indexing='ij')
    return evaluate(x.ravel(), y.ravel()).reshape(n, n)


def build_dtfc_surface(rules: str = 'paper', n: int = GRID_N) -> tuple[Surface, tuple]:
    """Stage 1 compiled on [-2z, 2z]^2 and the stage-2 thresholds."""
    sim, _u = torque_combiner_system(rules)
    z = TORQUE_Z_N_M
    values = _grid_surface(lambda a, b: evaluate_torque_combiner(sim, a, b), -2 * z, 2 * z, n)
    info = {'stage': 'dtfc_torque_combiner', 'rules': rules, 'z_n_m': z, 'z_out': Z_OUT,
            'defuzzify': 'centroid', 'inputs': ['e_tem1_n_m', 'e_tem2_n_m']}
    return Surface(-2 * z, 2 * z, values, info), selector_thresholds()


def build_speed_surface(n: int = GRID_N) -> Surface:
    sim, _u = speed_system()
    values = _grid_surface(lambda a, b: evaluate_speed(sim, a, b), -1.0, 1.0, n)
    return Surface(-1.0, 1.0, values, {'stage': 'fuzzy_pi_speed', 'sets': list(SPEED_SETS),
                                       'rules': 'MacVicar-Whelan', 'defuzzify': 'centroid',
                                       'inputs': ['e_normalised', 'de_normalised']})


def save_surface(path: Path, s: Surface, thresholds: tuple = ()) -> None:
    np.savez(path, lo=s.lo, hi=s.hi, values=s.values, thresholds=np.asarray(thresholds, float),
             info=json.dumps(s.info, sort_keys=True))


def load_surface(path: str | Path, stage: str, n_thresholds: int = 0) -> tuple[Surface, tuple]:
    """A shipped surface file; :class:`SurfaceError` names the file and what is wrong."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            lo, hi = float(f['lo']), float(f['hi'])
            values = np.array(f['values'], dtype=float)
            thresholds = tuple(float(t) for t in f['thresholds'])
            info = json.loads(str(f['info']))
    except FileNotFoundError:
        raise SurfaceError(f'fuzzy surface file {path}: not found (rebuild: python -m '
                           f'ev_controllers.fuzzy)') from None
    except Exception as exc:        # zip, key, value and json errors alike: a corrupt file
        raise SurfaceError(f'fuzzy surface file {path}: unreadable ({type(exc).__name__}: '
                           f'{exc})') from None
    if info.get('stage') != stage:
        raise SurfaceError(f'fuzzy surface file {path}: holds stage {info.get("stage")!r}, '
                           f'expected {stage!r}')
    if values.ndim != 2 or values.shape[0] != values.shape[1] or values.shape[0] < 2:
        raise SurfaceError(f'fuzzy surface file {path}: values must be a square grid of at '
                           f'least 2 x 2, got shape {values.shape}')
    if len(thresholds) != n_thresholds:
        raise SurfaceError(f'fuzzy surface file {path}: {len(thresholds)} thresholds, expected '
                           f'{n_thresholds}')
    if not (hi > lo and np.all(np.isfinite(values)) and all(map(np.isfinite, thresholds))):
        raise SurfaceError(f'fuzzy surface file {path}: non-finite values or empty range')
    return Surface(lo, hi, values, info), thresholds


def data_file(name: str) -> Path:
    """A file name from the parameters: absolute, or relative to the package's data/."""
    p = Path(name)
    return p if p.is_absolute() else DATA_DIR / p


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description='Rebuild the compiled fuzzy surfaces from their '
                                             'scikit-fuzzy definitions (data/*.npz).')
    ap.add_argument('--out-dir', type=Path, default=DATA_DIR)
    args = ap.parse_args(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    for rules in RULE_SETS:
        surface, thresholds = build_dtfc_surface(rules)
        path = args.out_dir / f'dtfc_surface_{rules}.npz'
        save_surface(path, surface, thresholds)
        print(f'{path}: {surface.n} x {surface.n}, thresholds {thresholds}')
    path = args.out_dir / 'fl_speed_surface.npz'
    save_surface(path, build_speed_surface())
    print(path)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

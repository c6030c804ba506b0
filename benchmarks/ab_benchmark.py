"""Interleaved A/B: what a change costs the plant kernel and the composed runner.

A git revision (``--base``, default HEAD) is checked out into a temporary worktree (and
``--work``, where given, into another; else the working tree is measured as it is); then,
round after round, one measuring process runs on the base's sources and one on the work's,
in alternating order (base first in odd rounds, the working tree first in even ones), so that
the machine's drifts (other load, clock, cache) fall on both alike. Each process has its own
numba cache and compiles before it measures. It times, on the paper route with PI and the
torque controller ``--torque-controller`` (default DTC):

- the plant kernel alone (``Plant.advance``, a control tick per call), in both mechanics
  modes, us per tick;
- the composed runner (``ev_rig.compose.runner.run``, recorded to MCAP) in vehicle mode, real-time
  factor.

Prints each round's figures and the median of the paired ratios (working tree / base; above 1:
the working tree is slower) with their spread; a shared 2-core machine moves single runs by
10-20 %, which the spread shows. No assertion.

``--work-plant-overlay`` and ``--work-controller-overlay`` (files of the config folder, or
paths; ":"-separated) run the working tree's side with them, ``--base-plant-overlay`` and
``--base-controller-overlay`` the base's (default: none): what a set of features costs
against the base without them (everything on: the losses, the dead time, the junction and
motor temperatures, the current limit, ...), or what a change costs with them on both sides.

    .venv/bin/python benchmarks/ab_benchmark.py [--base REV] [--work REV] [--rounds 5]
        [--seconds 2] [--torque-controller dtc]
        [--work-plant-overlay FILES] [--work-controller-overlay FILES]
        [--base-plant-overlay FILES] [--base-controller-overlay FILES]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ('kernel motor_only us/tick', 'kernel vehicle us/tick', 'runner vehicle us/tick')


def _files(names: str, config: Path) -> str:
    """``names`` (":"-separated) as paths: a bare name is a file of ``config``."""
    return os.pathsep.join(str(config / n) if os.sep not in n else n
                           for n in names.split(os.pathsep) if n)


def child(seconds: float, torque: str, plant_overlay: str = '',
          controller_overlay: str = '') -> dict:
    """The figures of the sources on this process's path (module docstring), with the
    overlays given."""
    from ev_common.config import config_dir
    from ev_controllers.inverter_controller import make_law
    from ev_plant.plant import Plant, RoadInput
    try:
        from ev_rig.compose.runner import run
        from ev_rig.compose.scenario import Scenario, resolve
    except ImportError:     # a base from before ev_rig was split by role
        from ev_rig.runner import run
        from ev_rig.scenario import Scenario, resolve

    out = {}
    config = config_dir()
    extra = {}
    if plant_overlay:
        extra['plant_params_file'] = os.pathsep.join(
            [str(config / 'plant.yaml'), _files(plant_overlay, config)])
    if controller_overlay:
        extra['controller_overlays'] = _files(controller_overlay, config)
    for mode in ('motor_only', 'vehicle'):
        r = resolve(Scenario(mechanics=mode, duration_s=seconds, torque_controller=torque,
                             speed_controller='pi', **extra))
        plant = Plant(r.plant)
        laws = [make_law(r.controller, r.plant.sim.ts_s) for _ in range(2)]
        road = RoadInput.flat(r.plant.tyre)
        plant.advance(*laws, road)      # compiles, untimed
        n = int(round(seconds / r.plant.sim.tc_s))
        t0 = time.perf_counter()
        for _ in range(n):
            plant.advance(*laws, road)
        out[f'kernel {mode} us/tick'] = (time.perf_counter() - t0) / n * 1e6
    with tempfile.TemporaryDirectory() as tmp:
        run(r, Path(tmp) / 'warm.mcap', progress=False)
        res = run(r, Path(tmp) / 'timed.mcap', progress=False)
    out['runner vehicle us/tick'] = res.wall_time_s / n * 1e6
    return out


def measure(tree: Path, cache: Path, seconds: float, torque: str,
            overlays: tuple[str, str] = ('', '')) -> dict:
    """One measuring process on the sources of ``tree``, with (plant, controller) overlays."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(str(p) for p in sorted((tree / 'src').glob('*/')))
    env['NUMBA_CACHE_DIR'] = str(cache)
    env['RIG_ROOT'] = str(tree)
    out = subprocess.run([sys.executable, __file__, '--child', '--seconds', str(seconds),
                          '--torque-controller', torque, '--work-plant-overlay', overlays[0],
                          '--work-controller-overlay', overlays[1]],
                         cwd=tree, env=env, capture_output=True, text=True)
    if out.returncode:
        sys.exit(f'the measuring process on {tree} failed:\n{out.stderr.strip()}')
    return json.loads(out.stdout.strip().splitlines()[-1])


def _short(rev: str) -> str:
    return subprocess.run(['git', 'rev-parse', '--short', rev], cwd=ROOT, check=True,
                          capture_output=True, text=True).stdout.strip()


def _checkout(rev: str, path: Path) -> Path:
    subprocess.run(['git', 'worktree', 'add', '--detach', '-q', str(path), rev], cwd=ROOT,
                   check=True)
    # each package's own metadata beside its sources, so that the measuring process finds the
    # checkout's plug-in entry points before those the environment's editable install names
    for setup_py in sorted(path.glob('src/*/setup.py')):
        subprocess.run([sys.executable, 'setup.py', '-q', 'egg_info'], cwd=setup_py.parent,
                       check=True, capture_output=True)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--base', default='HEAD', help='the git revision to compare against')
    ap.add_argument('--work', help='a git revision to measure instead of the working tree')
    ap.add_argument('--rounds', type=int, default=5, help='measuring rounds (each: both trees)')
    ap.add_argument('--seconds', type=float, default=2.0, help='simulated seconds per figure')
    ap.add_argument('--torque-controller', default='dtc',
                    help='the torque controller of every figure (a registered name)')
    ap.add_argument('--work-plant-overlay', default='',
                    help='plant files layered over plant.yaml on the working tree\'s side only')
    ap.add_argument('--work-controller-overlay', default='',
                    help='controller files layered over the defaults on the working tree\'s '
                         'side only')
    ap.add_argument('--base-plant-overlay', default='',
                    help='plant files layered over plant.yaml on the base\'s side')
    ap.add_argument('--base-controller-overlay', default='',
                    help='controller files layered over the defaults on the base\'s side')
    ap.add_argument('--child', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.seconds, args.torque_controller, args.work_plant_overlay,
                               args.work_controller_overlay)))
        return
    if args.rounds < 1:
        ap.error('--rounds must be at least 1')
    rev = _short(args.base)
    work_rev = _short(args.work) if args.work else 'the working tree'
    with tempfile.TemporaryDirectory(prefix='ab-') as tmp:
        base = _checkout(rev, Path(tmp) / 'base')
        work = _checkout(work_rev, Path(tmp) / 'work') if args.work else ROOT
        try:
            rounds = []
            for k in range(args.rounds):
                order = [('base', base), ('work', work)]
                if k % 2:
                    order.reverse()
                overlays = {'work': (args.work_plant_overlay, args.work_controller_overlay),
                            'base': (args.base_plant_overlay, args.base_controller_overlay)}
                got = {name: measure(tree, Path(tmp) / f'cache-{name}', args.seconds,
                                     args.torque_controller, overlays[name])
                       for name, tree in order}
                rounds.append(got)
                print(f'round {k + 1}/{args.rounds}: ' + ', '.join(
                    f'{f} {got["base"][f]:.1f} -> {got["work"][f]:.1f}' for f in FIGURES),
                    flush=True)
        finally:
            for tree in (base, work):
                if tree != ROOT:
                    subprocess.run(['git', 'worktree', 'remove', '--force', str(tree)],
                                   cwd=ROOT, check=False)
    print(f'{work_rev} against {rev}, {args.rounds} interleaved rounds, {args.seconds:g} s '
          'each; ratio = work / base (above 1: slower)')
    for name, (plant, controller) in overlays.items():
        print(f'{name}: plant overlay {plant or "-"}, controller overlay {controller or "-"}')
    print(f'{"figure":26s} {"base":>8s} {"work":>8s} {"ratio":>7s} {"min - max":>14s}')
    for f in FIGURES:
        ratios = [r['work'][f] / r['base'][f] for r in rounds]
        print(f'{f:26s} {statistics.median(r["base"][f] for r in rounds):8.1f} '
              f'{statistics.median(r["work"][f] for r in rounds):8.1f} '
              f'{statistics.median(ratios):7.3f} {min(ratios):6.3f} - {max(ratios):.3f}')


if __name__ == '__main__':
    main()

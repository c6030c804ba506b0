"""WLTP comparison of the control strategies (paper Figs 13-15, in vehicle mechanics):

    python -m ev_rig.wltp [--route wltc_class3b] [--combos dtc:pi,dtfc:fl,dtnc:ann | --grid]
                          [--out out/wltp] [--jobs 2]

Each combination of torque and speed controller drives the cycle in vehicle mode in the composed
runner (its own process; ``--jobs`` at a time) and is analysed from its bag
(``python -m ev_rig.run --analyze``): the GTR 15 speed-tolerance excursions, the net battery
energy per phase and over the cycle (kWh/100 km), the losses, the energy balance's residual and
the road-load cross-check. The same combinations also run the paper's 20 s route (motor_only,
the paper's own mechanics) for its energy. Prints one side-by-side table, writes ``wltp.md``,
``wltp.json`` and ``wltp_energy.png`` (energy per phase) into ``--out``.

The default combinations are the paper's pairings (each torque controller with the speed
controller of its own family); ``--grid`` runs all nine (about 9 x 2.5 min of CPU).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

from ev_controllers.params import (
    SPEED_CONTROLLERS,
    TORQUE_CONTROLLERS,
    default_controllers_files,
)
from ev_rig.energy import EnergyBreakdown
from ev_rig.scenario import Scenario, resolve

DEFAULT_COMBOS = (('dtc', 'pi'), ('dtfc', 'fl'), ('dtnc', 'ann'))
PAPER_ROUTE = 'paper_route'


def _controller_files(mechanics: str, overlay: str | None) -> str | None:
    """The rig's controller files for ``mechanics`` with ``overlay`` layered over them."""
    return overlay and os.pathsep.join([default_controllers_files(mechanics), overlay])


def run_one(route: str, mechanics: str, torque: str, speed: str, out: Path,
            duration_s: float | None = None, plant_params: str | None = None,
            controller_overlay: str | None = None) -> dict:
    """One run and its analysis in a child process; returns its metrics (JSON).
    ``plant_params``: the plant's parameter files (layered, ``os.pathsep``-separated);
    ``controller_overlay``: controller files layered over the rig's for the mechanics."""
    bag = out / f'{Path(route).stem}_{mechanics}_{torque}_{speed}.mcap'
    cmd = [sys.executable, '-m', 'ev_rig.run', '--route', route, '--mechanics', mechanics,
           '--torque-controller', torque, '--speed-controller', speed, '--out', str(bag),
           '--quiet', '--analyze'] + ([] if duration_s is None else ['--duration',
                                                                     str(duration_s)]) \
        + ([] if plant_params is None else ['--plant-params', plant_params]) \
        + ([] if controller_overlay is None else [
            '--controller-params', _controller_files(mechanics, controller_overlay)])
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f'{" ".join(cmd)} failed (exit {proc.returncode}):\n'
                           + '\n'.join(proc.stderr.splitlines()[-10:]))
    metrics = json.loads(bag.with_suffix('.metrics.json').read_text())
    metrics['wall_s'] = time.monotonic() - t0
    return metrics


def summary_row(m: dict, paper: dict | None) -> dict:
    """The figures of one combination that the table shows."""
    total = EnergyBreakdown(**m['energy'])
    phases = [EnergyBreakdown(**p) for p in m['energy_by_phase']]
    sim_w, trace_w = m['tractive_check_j']
    chem = max(total.chemical_j, 1e-9)
    row = {
        'torque_controller': m['torque_controller'], 'speed_controller': m['speed_controller'],
        'excursions': len(m['vehicle_speed_excursions']),
        'worst_excursion_km_per_h': max((e[2] for e in m['vehicle_speed_excursions']),
                                        default=0.0),
        'max_speed_error_km_per_h': m['vehicle_speed_error_max_km_per_h'],
        'phase_kwh_per_100km': {p.name: p.net_kwh_per_100km for p in phases},
        'net_kwh_per_100km': total.net_kwh_per_100km, 'net_kwh': total.net_j / 3.6e6,
        'distance_km': total.distance_m / 1e3, 'soc_end': total.soc_end,
        'copper_percent': 100 * total.copper_loss_j / chem,
        'inverter_percent': 100 * total.inverter_loss_j / chem,
        'inverter_conduction_percent': 100 * total.inverter_conduction_loss_j / chem,
        'inverter_switching_percent': 100 * total.inverter_switching_loss_j / chem,
        'iron_percent': 100 * total.iron_loss_j / chem,
        'flux_strategy': m.get('flux_strategy', 'rated'),
        'battery_percent': 100 * total.battery_loss_j / chem,
        'friction_tyre_percent': 100 * (total.friction_loss_j + total.tyre_loss_j) / chem,
        'brakes_percent': 100 * total.brake_loss_j / chem,
        'tractive_percent': 100 * total.tractive_j / chem,
        'residual_percent': 100 * total.residual_j / chem,
        'road_load_check_percent': 100 * (sim_w / trace_w - 1) if trace_w else math.nan,
        'torque_ripple_rms_n_m': sum(mm['torque_ripple_rms_n_m'] for mm in m['motors']) / 4,
        'switching_frequency_hz': switching_frequency_hz(m),
        'energy_returned_kwh': total.returned_j / 3.6e6,
        'wall_s': m.get('wall_s', math.nan),
    }
    if paper is not None:
        row['paper_route_drawn_wh'] = paper['energy_drawn_j'] / 3.6e3
        row['paper_route_net_wh'] = paper['energy_net_j'] / 3.6e3
    return row


def switching_frequency_hz(m: dict) -> float:
    """The mean switching frequency of both inverters' legs (commutations per second / 2) of
    a metrics record (RunMetrics as JSON)."""
    legs = [c for side in m.get('commutations_per_s', ()) for c in side]
    return 0.5 * sum(legs) / len(legs) if legs else math.nan


def table(rows: list[dict], route: str) -> str:
    phases = list(rows[0]['phase_kwh_per_100km']) if rows else []
    head = ' | '.join(phases)
    lines = [f'{route} in vehicle mode: GTR 15 tolerance and net battery energy '
             '(kWh/100 km per phase and over the cycle); share of the cells\' energy; the '
             'paper\'s 20 s route (motor_only) energy alongside', '',
             f'| torque + speed | excursions (worst km/h) | max abs v err (km/h) | {head} | '
             'cycle kWh/100 km | copper | iron | inverter cond. / sw. | battery | '
             'friction + tyre | brakes | '
             'tractive | '
             'balance residual | road load vs closed form | T ripple rms (N m) | '
             'switching frequency (kHz) | returned (kWh) | paper route drawn / net (Wh) |',
             '|---|---|---|' + '---|' * len(phases) + '---|' * 14]
    for r in rows:
        ph = ' | '.join(f'{r["phase_kwh_per_100km"][p]:.2f}' for p in phases)
        paper = (f'{r["paper_route_drawn_wh"]:.2f} / {r["paper_route_net_wh"]:.2f}'
                 if 'paper_route_net_wh' in r else '-')
        lines.append(
            f'| {r["torque_controller"].upper()} + {r["speed_controller"].upper()}'
            + ('' if r['flux_strategy'] == 'rated' else f' ({r["flux_strategy"]} flux)') + ' | '
            f'{r["excursions"]} ({r["worst_excursion_km_per_h"]:.2f}) | '
            f'{r["max_speed_error_km_per_h"]:.2f} | {ph} | {r["net_kwh_per_100km"]:.2f} | '
            f'{r["copper_percent"]:.1f} % | {r["iron_percent"]:.1f} % | '
            f'{r["inverter_conduction_percent"]:.2f} / {r["inverter_switching_percent"]:.2f} % | '
            f'{r["battery_percent"]:.1f} % | '
            f'{r["friction_tyre_percent"]:.1f} % | {r["brakes_percent"]:.2f} % | '
            f'{r["tractive_percent"]:.1f} % | {r["residual_percent"]:+.4f} % | '
            f'{r["road_load_check_percent"]:+.2f} % | {r["torque_ripple_rms_n_m"]:.2f} | '
            f'{r["switching_frequency_hz"] / 1e3:.2f} | {r["energy_returned_kwh"]:.3f} | '
            f'{paper} |')
    return '\n'.join(lines)


def write_plot(rows: list[dict], out: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    phases = list(rows[0]['phase_kwh_per_100km']) + ['cycle']
    fig, ax = plt.subplots(figsize=(9, 4.5))
    width = 0.8 / len(rows)
    x = np.arange(len(phases))
    for k, r in enumerate(rows):
        vals = [r['phase_kwh_per_100km'][p] for p in phases[:-1]] + [r['net_kwh_per_100km']]
        ax.bar(x + k * width, vals, width,
               label=f'{r["torque_controller"].upper()} + {r["speed_controller"].upper()}')
    ax.set_xticks(x + 0.4 - width / 2, phases)
    ax.set_ylabel('net battery energy (kWh/100 km)')
    ax.set_title('Energy per WLTC phase by control strategy (cf. paper Figs 13-14)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / 'wltp_energy.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _combos(text: str) -> list[tuple[str, str]]:
    out = []
    for part in text.split(','):
        t, _sep, s = part.partition(':')
        if t not in TORQUE_CONTROLLERS or s not in SPEED_CONTROLLERS:
            raise argparse.ArgumentTypeError(
                f'{part!r}: expected torque:speed with torque in {TORQUE_CONTROLLERS} and '
                f'speed in {SPEED_CONTROLLERS}')
        out.append((t, s))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.wltp', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--route', default='wltc_class3b', help='cycle (default: wltc_class3b)')
    ap.add_argument('--combos', type=_combos, default=list(DEFAULT_COMBOS),
                    help='torque:speed pairs, comma-separated (default: dtc:pi,dtfc:fl,dtnc:ann)')
    ap.add_argument('--grid', action='store_true', help='all nine combinations')
    ap.add_argument('--out', type=Path, default=Path('out/wltp'))
    ap.add_argument('--jobs', type=int, default=2, help='runs at a time (default 2)')
    ap.add_argument('--duration', type=float,
                    help='simulate only the first seconds of the cycle (a quick look)')
    ap.add_argument('--plant-params',
                    help='plant parameter file(s), ":"-separated and layered (e.g. plant.yaml '
                         'and inverter_losses.plant.yaml)')
    ap.add_argument('--controller-overlay',
                    help='controller file(s), ":"-separated, layered over the files the rig '
                         'uses for each run\'s mechanics (e.g. controllers_loss_min_flux.yaml)')
    args = ap.parse_args(argv)
    combos = [(t, s) for t in TORQUE_CONTROLLERS for s in SPEED_CONTROLLERS] if args.grid \
        else args.combos
    jobs = [(args.route, 'vehicle', t, s, args.duration) for t, s in combos] + \
           [(PAPER_ROUTE, 'motor_only', t, s, None) for t, s in combos]
    from ev_common.config import ConfigError
    try:        # every run's files and values, before the first run (as ev_rig.run checks)
        for route, mechanics, t, s, duration in jobs:
            resolve(Scenario(route=route, mechanics=mechanics, torque_controller=t,
                             speed_controller=s, duration_s=duration,
                             plant_params_file=args.plant_params,
                             controllers_file=_controller_files(mechanics,
                                                                args.controller_overlay)))
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    print(f'{len(combos)} combination(s) on {args.route} (vehicle) and {PAPER_ROUTE} '
          f'(motor_only), {args.jobs} at a time; bags and plots in {args.out}', flush=True)
    results: dict[tuple, dict] = {}
    t0 = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = {pool.submit(run_one, *job[:4], args.out, job[4], args.plant_params,
                               args.controller_overlay): job[:4] for job in jobs}
        for fut in concurrent.futures.as_completed(futures):
            job = futures[fut]
            results[job] = fut.result()
            print(f'  done {job[0]} {job[2].upper()} + {job[3].upper()} in '
                  f'{results[job]["wall_s"]:.0f} s ({time.monotonic() - t0:.0f} s so far)',
                  flush=True)
    rows = [summary_row(results[(args.route, 'vehicle', t, s)],
                        results.get((PAPER_ROUTE, 'motor_only', t, s))) for t, s in combos]
    text = table(rows, args.route)
    print('\n' + text)
    (args.out / 'wltp.md').write_text(text + '\n')
    (args.out / 'wltp.json').write_text(json.dumps(rows, indent=1))
    print(f'\nwrote {args.out / "wltp.md"}, {args.out / "wltp.json"}, '
          f'{write_plot(rows, args.out)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

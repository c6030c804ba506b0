"""WLTP comparison of the control strategies (paper Figs 13-15, in vehicle mechanics):

    python -m ev_rig.wltp [--route wltc_class3b]
                          [--controller-pairs dtc:pi,dtfc:fl,dtnc:ann | --grid]
                          [--plant-params FILES] [--controller-overlay FILES]
                          [--out out/wltp] [--workers 2] [--scheduler tcp://HOST:PORT]

The study is a sweep (ev_rig.sweep; it writes ``sweep.yaml`` into ``--out``, the shipped
``ros2_ws/config/sweeps/wltp.yaml`` is its default): each combination of torque and speed
controller drives the cycle in vehicle mode in the composed runner, on a Dask worker, and is
analysed from its bag there: the GTR 15 speed-tolerance excursions, the net battery
energy per phase and over the cycle (kWh/100 km), the losses, the energy balance's residual and
the road-load cross-check. The same combinations also run the paper's 20 s route (motor_only,
the paper's own mechanics) for its energy. Prints one side-by-side table, writes ``wltp.md``,
``wltp.json`` and ``wltp_energy.png`` (energy per phase) into ``--out``.

The default combinations are the paper's pairings (each torque controller with the speed
controller of its own family); ``--grid`` runs all nine (about 9 x 2 min of CPU). A rerun
skips the runs already finished (``--fresh`` forgets them); the sweep's own table
(``results.parquet``, ``results.md``) is written beside the study's.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ev_controllers.params import (
    SPEED_CONTROLLERS,
    TORQUE_CONTROLLERS,
)
from ev_rig.analysis.energy import EnergyBreakdown
from ev_rig.studies.sweep import Report, add_sweep_arguments, run_study

DEFAULT_COMBOS = (('dtc', 'pi'), ('dtfc', 'fl'), ('dtnc', 'ann'))
PAPER_ROUTE = 'paper_route'


def sweep_document(route: str, combos, duration_s: float | None = None,
                   plant_params: str | None = None,
                   controller_overlay: str | None = None) -> dict:
    """The study as a sweep file (ev_rig.sweep): each combination (a group axis ``strategy``)
    on two legs (a group axis ``leg``): the cycle in vehicle mechanics, and the paper's
    20 s route in motor_only mechanics for its energy; no bag kept (the figures are the
    analysis', computed on the workers)."""
    legs = []
    for leg_route, mechanics, duration in ((route, 'vehicle', duration_s),
                                           (PAPER_ROUTE, 'motor_only', None)):
        leg: dict = {'route': leg_route, 'mechanics': mechanics}
        if duration is not None:
            leg['duration_s'] = float(duration)
        legs.append(leg)
    doc: dict = {'name': 'wltp', 'base': {}, 'axes': {
        'strategy': [{'torque_controller': t, 'speed_controller': sc} for t, sc in combos],
        'leg': legs}, 'record': 'none', 'report': 'wltp'}
    if plant_params:
        doc['base']['plant_params_file'] = plant_params
    if controller_overlay:      # over the controller files of each leg's mechanics
        doc['base']['controller_overlays'] = controller_overlay
    return doc


class WltpReport(Report):
    """The study's table and plot (ev_rig.studies.sweep.Report) from each run's metrics (JSON): the
    cycle's runs in the table, each with the paper route's energy of its combination."""

    run_data = False

    def row(self, _metrics, _data, metrics_json: dict) -> dict:
        return metrics_json

    def figures(self, sweep, results: list[dict]) -> dict | None:
        """The cycle's route and its rows (summary_row), or None without a run of it."""
        by_leg: dict[tuple, dict] = {}
        for r in results:
            leg, strategy = r['values']['leg'], r['values']['strategy']
            m = dict(r['report'], wall_s=r['wall_s'])
            by_leg[(leg['mechanics'], strategy['torque_controller'],
                    strategy['speed_controller'])] = m
        route = next((r['values']['leg']['route'] for r in results
                      if r['values']['leg']['mechanics'] == 'vehicle'), '')
        rows = [summary_row(m, by_leg.get(('motor_only', t, sc)))
                for (mech, t, sc), m in by_leg.items() if mech == 'vehicle']
        return {'route': route, 'rows': rows} if rows else None

    def render(self, figures: dict) -> str:
        return table(figures['rows'], figures['route'])

    def write(self, sweep, results: list[dict], out_dir: Path, plots: bool = True
              ) -> tuple[str, list[Path]]:
        figures = self.figures(sweep, results)
        if figures is None:
            return 'wltp: no run of the cycle finished', []
        rows = figures['rows']
        text = self.render(figures)
        files = [out_dir / 'wltp.md', out_dir / 'wltp.json']
        files[0].write_text(text + '\n')
        files[1].write_text(json.dumps(rows, indent=1))
        if plots:
            files.append(write_plot(rows, out_dir))
        return text, files


REPORT = WltpReport()
render = REPORT.render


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
        'copper_magnetising_percent': copper_magnetising_percent(m),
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


def copper_magnetising_percent(m: dict) -> float:
    """The magnetising current's share of the copper loss over the recorded switching periods
    (ev_rig.analysis.energy.copper_loss_split_j) of a metrics record; NaN without samples."""
    mag = sum(mm.get('copper_loss_magnetising_j', math.nan) for mm in m['motors'])
    torque = sum(mm.get('copper_loss_torque_j', math.nan) for mm in m['motors'])
    return 100 * mag / (mag + torque) if mag + torque > 0 else math.nan


def switching_frequency_hz(m: dict) -> float:
    """The mean switching frequency of both inverters' legs (commutations per second / 2) of
    a metrics record (RunMetrics as JSON)."""
    legs = [c for side in m.get('commutations_per_s', ()) for c in side]
    return 0.5 * sum(legs) / len(legs) if legs else math.nan


def table(rows: list[dict], route: str) -> str:
    phases = list(rows[0]['phase_kwh_per_100km']) if rows else []
    head = ' | '.join(phases)
    lines = [f'{route} in vehicle mode: GTR 15 tolerance and net battery energy '
             '(kWh/100 km per phase and over the cycle); share of the cells\' energy (of the '
             'copper loss, the magnetising current\'s part over the recorded switching '
             'periods, in the rotor-flux frame); the paper\'s 20 s route (motor_only) energy '
             'alongside', '',
             f'| torque + speed | excursions (worst km/h) | max abs v err (km/h) | {head} | '
             'cycle kWh/100 km | copper (magnetising part) | iron | inverter cond. / sw. | '
             'battery | '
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
            f'{r["copper_percent"]:.1f} % ({r["copper_magnetising_percent"]:.0f} %) | '
            f'{r["iron_percent"]:.1f} % | '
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.wltp', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    from ev_rig.cli import add
    add(ap, 'route', 'controller-pairs', 'duration', 'plant-params', 'controller-overlay',
        defaults={'route': 'wltc_class3b', 'controller-pairs': list(DEFAULT_COMBOS)},
        helps={'route': 'the cycle (default: wltc_class3b)',
               'controller-pairs': 'torque:speed controller pairs, comma-separated (default: '
                                   'dtc:pi,dtfc:fl,dtnc:ann)',
               'duration': 'simulate only the first seconds of the cycle (a quick look)'})
    ap.add_argument('--grid', action='store_true', help='all nine combinations')
    ap.add_argument('--out', type=Path, default=Path('out/wltp'))
    add_sweep_arguments(ap)
    ap.add_argument('--jobs', type=int, dest='workers', help=argparse.SUPPRESS)  # the old name
    args = ap.parse_args(argv)
    combos = [(t, s) for t in TORQUE_CONTROLLERS for s in SPEED_CONTROLLERS] if args.grid \
        else args.controller_pairs
    doc = sweep_document(args.route, combos, args.duration, args.plant_params,
                         args.controller_overlay)
    from ev_rig.results import command_line
    return run_study(doc, args.out, args, command_line('python -m ev_rig.wltp', argv))


if __name__ == '__main__':
    sys.exit(main())

"""The paper's comparison (Table 3, Figs 11-14): the paper route in motor_only mechanics for the
3 x 3 grid of torque controllers (DTC, DTFC, DTNC) x speed controllers (PI, FL, ANN).

    python -m ev_rig.compare [--out out/compare] [--torque-controller dtc,dtfc]
                             [--speed-controller pi] [--scenario hot_rl_motor]
                             [--controller-params FILES] [--controller-overlay FILES]
                             [--plant-params FILES] [--workers N | --scheduler ADDR | --serial]

The study is a sweep (ev_rig.sweep, ``report: compare``; with the defaults it is the shipped
``ros2_ws/config/sweeps/compare.yaml``): it writes ``sweep.yaml`` into ``--out`` and runs it on
a local Dask cluster; each worker analyses its run and computes its cell; a rerun skips the
runs already finished (``--fresh`` forgets them).

``--scenario`` runs the grid on a scenario file instead (ros2_ws/config/scenarios; e.g.
``hot_rl_motor``, where the left inverter's two motors differ); ``--controller-params`` layers
controller files (e.g. controllers.yaml and dtfc_symmetric.yaml, DTFC with the symmetric rule
table); ``--plant-params`` layers plant files (e.g. plant.yaml, iron_loss.plant.yaml and
inverter_losses.plant.yaml: the motors' iron loss and the inverters' losses, whose energies
then fill the loss table). Besides Table 3's figures each cell reports the *conflict share*:
the share of the switching periods in which the two motors of one inverter ask for different
torque actions (their torque states differ, one at 0 and the other at +/-1 included), the
periods in which the torque-error combination (the DTC rule table, DTFC's Table 1) decides;
the laws count them in their state (``torque_conflicts``, ev_controllers.dtc), so the share is
exact. With four equal motors it is nil.

Each combination runs in the composed runner (the ROS graph gives the same bags: tests) and is
recorded (``OUT/runs/<key>/run.mcap``); every figure below is computed from those bags by
ev_rig.analysis. Prints a table in the layout of the paper's Table 3 (rise time, overshoot,
steady-state speed error per speed controller) with the paper's values beside ours, then torque
ripple against the +/- 0.5 N m band, flux ripple and energy; writes ``table.md``,
``compare.json`` and the comparison plots
``speed_zoom.png`` (Fig 12), ``torque.png`` (Fig 11) and ``energy.png`` (Figs 13-14).

The paper's Table 3 gives one value per speed controller and does not say which torque
controller each was measured with; its values are printed beside every row.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from ev_controllers.params import SPEED_CONTROLLERS, TORQUE_CONTROLLERS
from ev_rig.analysis.data import RunData, RunMetrics
from ev_rig.analysis.metrics import PAPER_TABLE3, load_run
from ev_rig.studies.sweep import Report, add_sweep_arguments, run_study

WHEEL = 'fr'      # the paper's Fig 12 shows the right front motor


@dataclasses.dataclass(frozen=True)
class Cell:
    torque_controller: str
    speed_controller: str
    bag: str
    rise_time_s: float
    overshoot_percent: float
    steady_state_error_percent: float
    torque_ripple_rms_n_m: float
    torque_outside_band_fraction: float
    flux_ripple_rms_wb: float
    energy_net_wh: float
    energy_drawn_wh: float
    conflict_share: float
    #: the mean switching frequency of both inverters' legs (Hz)
    switching_frequency_hz: float
    #: losses over the run (Wh): the four motors' copper and iron, both inverters' conduction
    #: and switching (0 where the plant parameters leave that loss out)
    copper_loss_wh: float
    iron_loss_wh: float
    inverter_conduction_loss_wh: float
    inverter_switching_loss_wh: float


def _mean(xs) -> float:
    v = [x for x in xs if not math.isnan(x)]
    return float(np.mean(v)) if v else float('nan')


def conflict_share(d: RunData) -> float:
    """Share of the run's switching periods, over both inverters, in which the two motors'
    torque states differed: each law's ``torque_conflicts`` count at the last tick's end over
    the periods run. NaN for a law that does not count them, or a run of no tick."""
    from ev_common.topics import SIDES
    n = len(d.t_cmd)
    plant = d.metadata.get('rig.plant', {}).get('sim', {})
    periods = n * int(round(float(plant.get('tc_s', 0.0)) / float(plant.get('ts_s', 1.0))))
    if periods == 0 or any('torque_conflicts' not in d.law_state[s] for s in SIDES):
        return float('nan')
    return float(np.mean([d.law_state[s]['torque_conflicts'][n - 1] for s in SIDES]) / periods)


def cell_of(m: RunMetrics, d: RunData) -> Cell:
    """The grid cell of one run: the headline step (first rising reference step) and the
    ripple figures, each the mean over the four motors."""
    steps = [m.headline_step(mm) for mm in m.motors]
    steps = [s for s in steps if s is not None]
    return Cell(m.torque_controller, m.speed_controller, m.bag,
                _mean(s.rise_time_s for s in steps), _mean(s.overshoot_percent for s in steps),
                _mean(mm.steady_state_error_percent for mm in m.motors),
                _mean(mm.torque_ripple_rms_n_m for mm in m.motors),
                _mean(mm.torque_outside_band_fraction for mm in m.motors),
                _mean(mm.flux_ripple_rms_wb for mm in m.motors),
                m.energy_net_j / 3600.0, m.energy_drawn_j / 3600.0,
                conflict_share(d),
                float(np.mean([m.switching_frequency_hz(s) for s in ('left', 'right')])),
                *(x / 3600.0 for x in (m.energy.copper_loss_j, m.energy.iron_loss_j,
                                       m.energy.inverter_conduction_loss_j,
                                       m.energy.inverter_switching_loss_j)))


def sweep_document(torques, speeds, scenario: str | None = None,
                   controller_params: str | None = None,
                   plant_params: str | None = None,
                   controller_overlays: str | None = None) -> dict:
    """The comparison as a sweep file (ev_rig.sweep): the grid of torque x speed controllers
    on the paper route in motor_only mechanics (or on ``scenario``), each bag kept with the
    scenario's recording profile (the plots read them), reported as this study."""
    base: dict = {'scenario': scenario} if scenario else {'route': 'paper_route',
                                                          'mechanics': 'motor_only'}
    if controller_params:
        base['controllers_file'] = controller_params
    if plant_params:
        base['plant_params_file'] = plant_params
    if controller_overlays:
        base['controller_overlays'] = controller_overlays
    return {'name': 'compare', 'base': base,
            'axes': {'torque_controller': list(torques), 'speed_controller': list(speeds)},
            'record': 'scenario', 'report': 'compare'}


class CompareReport(Report):
    """The comparison's tables and plots (ev_rig.studies.sweep.Report): each run's :class:`Cell`,
    computed on the worker from the run's analysis."""

    def row(self, metrics: RunMetrics, data: RunData, _metrics_json: dict) -> dict:
        return dataclasses.asdict(cell_of(metrics, data))

    def figures(self, sweep, results: list[dict]) -> list[dict] | None:
        return [r['report'] for r in results] or None

    def render(self, figures: list[dict]) -> str:
        return table([Cell(**c) for c in figures])

    def write(self, sweep, results: list[dict], out_dir: Path, plots: bool = True
              ) -> tuple[str, list[Path]]:
        figures = self.figures(sweep, results)
        if not figures:
            return 'comparison: no run finished', []
        cells = [Cell(**c) for c in figures]
        text = self.render(figures)
        files = [out_dir / 'table.md', out_dir / 'compare.json']
        files[0].write_text(text + '\n')
        files[1].write_text(json.dumps(figures, indent=1))
        if plots and all(Path(c.bag).exists() for c in cells):
            files += write_plots(cells, out_dir)
        return text, files


REPORT = CompareReport()
render = REPORT.render


def _f(x: float, spec: str) -> str:
    return 'n/a' if math.isnan(x) else format(x, spec)


def table(cells: list[Cell]) -> str:
    """Table 3's layout (columns per speed controller) and the ripple/energy table."""
    speeds = [s for s in SPEED_CONTROLLERS if any(c.speed_controller == s for c in cells)]
    torques = [t for t in TORQUE_CONTROLLERS if any(c.torque_controller == t for c in cells)]
    by = {(c.torque_controller, c.speed_controller): c for c in cells}
    head = ' / '.join(s.upper() for s in speeds)
    lines = ['Speed response, mean of the four motors: rise time and overshoot at the first '
             'rising reference step (9.5 s, 50 -> 70 km/h), speed error the mean over the ends '
             'of the route\'s constant-reference stretches; paper Table 3 in the last row',
             '',
             f'| torque ctl | rise time (s): {head} | overshoot (%): {head} | '
             f'speed error (%): {head} |',
             '|---|' + '---|' * 3]

    def row(label, get):
        parts = []
        for k in range(3):
            parts.append(' / '.join(get(s, k) for s in speeds))
        return f'| {label} | ' + ' | '.join(parts) + ' |'
    fmt = ('.4f', '.2f', '.3f')
    fields = ('rise_time_s', 'overshoot_percent', 'steady_state_error_percent')
    for t in torques:
        lines.append(row(t.upper(), lambda s, k, t=t: _f(getattr(by[(t, s)], fields[k]), fmt[k])
                         if (t, s) in by else '-'))
    lines.append(row('paper', lambda s, k: format(PAPER_TABLE3[s.upper()][k], fmt[k])))
    cells_in_order = [by[(t, s)] for t in torques for s in speeds if (t, s) in by]

    def cell_table(title: str, head: str, cols) -> list[str]:
        """A table of one row per cell: ``cols`` gives a row's values after its name."""
        rows = [f'| {c.torque_controller.upper()} + {c.speed_controller.upper()} | '
                + ' | '.join(cols(c)) + ' |' for c in cells_in_order]
        return ['', title, '', f'| torque + speed | {head} |',
                '|---|' + '---|' * (head.count('|') + 1), *rows]
    lines += cell_table(
        'Ripple on steady, unsaturated switching periods (band +/- 0.5 N m) and battery energy '
        'over the 20 s route',
        'T ripple rms (N m) | outside band | flux ripple rms (Wb) | drawn (Wh) | net (Wh) | '
        'conflict share | switching frequency (kHz)',
        lambda c: (_f(c.torque_ripple_rms_n_m, '.2f'),
                   f'{_f(100 * c.torque_outside_band_fraction, ".1f")} %',
                   _f(c.flux_ripple_rms_wb, '.4f'), _f(c.energy_drawn_wh, '.2f'),
                   _f(c.energy_net_wh, '.2f'), f'{_f(100 * c.conflict_share, ".2f")} %',
                   _f(c.switching_frequency_hz / 1e3, '.2f')))
    lines += cell_table(
        'Losses over the route (Wh): the four motors and both inverters',
        'copper | iron | inverter conduction | inverter switching | inverter total | '
        'switching frequency (kHz) | drawn (Wh)',
        lambda c: (f'{c.copper_loss_wh:.2f}', f'{c.iron_loss_wh:.2f}',
                   f'{c.inverter_conduction_loss_wh:.2f}',
                   f'{c.inverter_switching_loss_wh:.2f}',
                   f'{c.inverter_conduction_loss_wh + c.inverter_switching_loss_wh:.2f}',
                   _f(c.switching_frequency_hz / 1e3, '.2f'), _f(c.energy_drawn_wh, '.2f')))
    return '\n'.join(lines)


def write_plots(cells: list[Cell], out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    runs = {(c.torque_controller, c.speed_controller): load_run(c.bag) for c in cells}
    files = []
    i_w = ['fl', 'fr', 'rl', 'rr'].index(WHEEL)

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    # Fig 12 (b): speed zoom on the 9.5 s step, right front motor
    fig, ax = plt.subplots(figsize=(9, 5))
    ref_drawn = False
    for (t, s), d in runs.items():
        sel = (d.t_plant >= 9.45) & (d.t_plant <= 9.9)
        ax.plot(d.t_plant[sel], d.wheel_speed[sel, i_w], lw=1, label=f'{t.upper()} + {s.upper()}')
        if not ref_drawn:
            sc = (d.t_cmd >= 9.45) & (d.t_cmd <= 9.9)
            ax.plot(d.t_cmd[sc], d.wheel_ref[sc, i_w], 'k--', lw=1, label='reference')
            ref_drawn = True
    ax.set_xlabel('time (s)')
    ax.set_ylabel(f'{WHEEL} wheel speed (rad/s)')
    ax.set_title('Speed response at the 9.5 s step (cf. paper Fig 12 b)')
    ax.legend(fontsize=8, ncol=3)
    save(fig, 'speed_zoom.png')
    # Fig 11: torque against its reference over 20 ms of the straight at 70 km/h
    fig, ax = plt.subplots(figsize=(9, 5))
    for (t, s), d in runs.items():
        if s != cells[0].speed_controller:      # the torque controllers, one speed loop
            continue
        ts = d.sample('t_s')
        sel = (ts >= 11.0) & (ts < 11.02)
        ax.step(ts[sel], d.sample(f'torque_n_m_{WHEEL}')[sel], where='post', lw=0.8,
                label=f'{t.upper()} + {s.upper()}')
    d0 = next(iter(runs.values()))
    sc = (d0.t_cmd >= 11.0) & (d0.t_cmd < 11.02)
    ax.step(d0.t_cmd[sc], d0.torque_ref[sc, i_w], 'k--', where='post', lw=1,
            label='reference (first run)')
    ax.set_xlabel('time (s)')
    ax.set_ylabel(f'{WHEEL} motor torque (N m)')
    ax.set_title('Electromagnetic torque, 20 ms at 70 km/h (cf. paper Fig 11)')
    ax.legend(fontsize=8)
    save(fig, 'torque.png')
    # Figs 13-14: battery energy
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for (t, s), d in runs.items():
        e = (d.state['terminal_energy_out_j'] - d.state['terminal_energy_in_j']) / 3600.0
        for a in (a1, a2):
            a.plot(d.t_plant, e, lw=1, label=f'{t.upper()} + {s.upper()}')
    a1.set_title('Net battery energy (cf. Fig 13)')
    a2.set_title('Zoom, last 2 s (cf. Fig 14)')
    a2.set_xlim(18.0, 20.0)
    ends = [((d.state['terminal_energy_out_j'] - d.state['terminal_energy_in_j']) / 3600.0)
            for d in runs.values()]
    lo = min(float(np.min(e[d.t_plant >= 18.0])) for e, d in zip(ends, runs.values()))
    hi = max(float(np.max(e)) for e in ends)
    a2.set_ylim(lo - 0.2, hi + 0.2)
    for a in (a1, a2):
        a.set_xlabel('time (s)')
        a.set_ylabel('energy (Wh)')
    a1.legend(fontsize=7)
    save(fig, 'energy.png')
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.compare', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--out', type=Path, default=Path('out/compare'))
    from ev_rig.cli import add
    add(ap, 'torque-controller', 'speed-controller', 'scenario', 'controller-params',
        'controller-overlay', 'plant-params', lists=True,
        defaults={'torque-controller': ','.join(TORQUE_CONTROLLERS),
                  'speed-controller': ','.join(SPEED_CONTROLLERS)},
        helps={'scenario': 'a scenario file or shipped name (default: the paper route in '
                           'motor_only mechanics)'})
    add_sweep_arguments(ap)
    args = ap.parse_args(argv)
    from ev_common.config import ConfigError, name_list
    try:
        doc = sweep_document(name_list(args.torque_controller, TORQUE_CONTROLLERS,
                                       'torque controller(s)'),
                             name_list(args.speed_controller, SPEED_CONTROLLERS,
                                       'speed controller(s)'),
                             args.scenario, args.controller_params, args.plant_params,
                             args.controller_overlay)
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    from ev_rig.results import command_line
    return run_study(doc, args.out, args, command_line('python -m ev_rig.compare', argv))


if __name__ == '__main__':
    sys.exit(main())

"""The master-strategy study: what each way of serving two motors from one inverter does when
the two motors differ.

    python -m ev_rig.vmsc [--out out/vmsc] [--long] [--scenarios a,b]
                          [--master-strategy vmsc,mean]
                          [--torque-controller dtc] [--speed-controller pi] [--workers 2]
                          [--controller-overlay FILES] [--plant-overlay FILES]

The study is a sweep (ev_rig.studies.sweep; it writes ``sweep.yaml`` into ``--out``, rerun with
``python -m ev_rig.sweep``; a rerun skips the runs already finished, ``--fresh`` forgets them).
It runs the shipped scenarios (ros2_ws/config/scenarios) a. ``hot_rl_motor`` (rotor resistance
+30 % on rl, paper route, motor_only), b. ``ice_patch_fl`` (fl on ice for 1 s at 70 km/h,
vehicle), c. ``mu_split_start`` (left wheels on ice, right dry, from rest, vehicle, 10 s) and,
with ``--long``, d. ``worn_tyre_rr`` (rr radius -2 %, WLTC 3b, vehicle) for each master strategy
(ev_controllers.dtc: vmsc, fixed_front, fixed_rear, mean, max_flux) in the composed runner on
the sweep's Dask workers, keeps each bag (``runs/<key>/run.mcap``, the scenario's own recording
profile) and computes from it, on the worker:

- per wheel: speed error (rms and largest, km/h at the wheel's own radius), mean torque and the
  torque error T - T* (rms over the recorded switching periods of a magnetised motor), the
  stator flux magnitude |psi_s| (least and largest once the motor has first reached the lower
  edge of the flux band, psi* - b_phi, so that the build-up at the start is left out; and its
  rms error against the reference over the periods in which that motor's flux was not the
  regulated one: the slave's), the largest longitudinal slip (vehicle mode), the largest stator
  current amplitude and |torque|, and whether the motor was out of control (below);
- per inverter: the number of master changes and their first times;
- the battery energy (net and drawn) and the copper loss;
- with a current limit (``dtc.current_limit_a`` > 0, e.g. ``--controller-overlay
  ros2_ws/config/controllers_current_limit.yaml``), per inverter: how long a torque
  reference was held at its limit and how many vectors the limit overrode (ev_controllers.dtc,
  step 6); the table then has a column for them.

A motor *pulls out* when its rotor slip frequency stays past the breakdown slip of constant
stator flux, |omega_e - p omega_m| > R_r / (sigma L_r) (the maximum of the steady-state torque
T(omega_sl) = 3/2 p (1 - sigma) psi_s^2 / (sigma L_s) omega_sl tau_r' / (1 + (omega_sl tau_r')^2),
tau_r' = sigma L_r / R_r), for at least ``PULL_OUT_S``: past it more slip gives less torque and
the motor cannot follow its reference. omega_e is the mean rate of the motor's stator flux angle
over each tick. A torque step passes the breakdown slip for a tick or two (DTC turns the stator
flux faster than the rotor flux can follow, for a few tau_r' = 9 ms), which is not a pull-out.

A motor is also *out of control* when its flux is too low for the torque asked of it: the
breakdown torque of its tick's mean flux, T_max = 3/4 p (1 - sigma) |psi_s|^2 / (sigma L_s)
(the maximum of T(omega_sl) above, at omega_sl tau_r' = 1), stays below its reference |T*|
for at least ``PULL_OUT_S``, once the motor has first been magnetised: then no slip can give
the torque, whatever the slip criterion says. The table names each such motor with its
reason (slip, flux).

A run that fails (a diverging plant) is a row with its error in the sweep's table
(``results.md``); the study's table holds the runs that finished.

Writes ``table.md``, ``vmsc.json`` (one record per finished run: scenario, strategy,
master_changes per side and the figures above) and per scenario ``<scenario>.png`` (torque and
flux of the side whose motors differ, per strategy), beside the sweep's ``results.md`` and
``results.parquet``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from ev_common.config import ConfigError, from_mapping, name_list
from ev_common.plugins import speed_controllers, torque_controllers
from ev_common.topics import SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_common.units import KM_PER_H_PER_M_PER_S
from ev_controllers.params import MASTER_STRATEGIES
from ev_plant.params import PlantParams
from ev_rig.studies.sweep import Report, add_sweep_arguments, run_study

#: The study's scenarios (ros2_ws/config/scenarios) by letter, and the side whose motors
#: differ (the table shows that side's motors).
SCENARIOS = {'a': ('hot_rl_motor', 'left'), 'b': ('ice_patch_fl', 'left'),
             'c': ('mu_split_start', 'left')}
LONG_SCENARIOS = {'d': ('worn_tyre_rr', 'right')}
#: The side whose motors differ, by scenario name (a scenario not in the study: left).
SIDE_OF = {name: side for name, side in (*SCENARIOS.values(), *LONG_SCENARIOS.values())}
#: How long the slip frequency must stay past breakdown to count as a pull-out (s): ~5
#: transient rotor time constants sigma L_r / R_r (9 ms), well past a torque step's transient.
PULL_OUT_S = 0.05
#: How many master-change times a record keeps per side (the count is always complete).
CHANGE_TIMES_KEPT = 20


@dataclasses.dataclass(frozen=True)
class WheelFigures:
    wheel: str
    speed_error_rms_km_per_h: float
    speed_error_max_km_per_h: float
    torque_mean_n_m: float
    torque_error_rms_n_m: float
    flux_min_wb: float
    flux_max_wb: float
    #: rms of |psi_s| - psi* over the periods in which the other motor's flux was regulated
    #: (every period in mean mode; NaN if this motor was always the master)
    flux_error_rms_as_slave_wb: float
    slip_max: float
    #: rotor slip frequency past the breakdown slip for PULL_OUT_S or longer (docstring)
    pulled_out: bool
    slip_frequency_max_rad_per_s: float
    breakdown_slip_frequency_rad_per_s: float
    #: the longest time the slip frequency stayed past breakdown (s)
    beyond_breakdown_longest_s: float
    #: the largest stator current amplitude |i_s| (A, a phase current's peak) and |torque|
    #: (N m) over the recorded switching periods
    current_peak_a: float = math.nan
    torque_peak_n_m: float = math.nan
    #: the longest time its flux was too low for the torque asked of it, the breakdown torque
    #: of its flux below |T*| (s), and whether that lasted PULL_OUT_S or longer (docstring)
    flux_short_longest_s: float = math.nan
    flux_collapsed: bool = False


@dataclasses.dataclass(frozen=True)
class VmscRun:
    scenario: str
    strategy: str
    torque_controller: str
    speed_controller: str
    side: str
    bag: str
    error: str
    master_changes: dict
    master_change_times_s: dict
    wheels: tuple
    energy_net_wh: float
    energy_drawn_wh: float
    copper_loss_wh: float
    distance_m: float
    #: the controllers' current limit (A; 0: none), and per side the time a torque reference
    #: was held at the law's limit (s) and the vectors the limit overrode
    current_limit_a: float = 0.0
    torque_limited_s: dict = dataclasses.field(default_factory=dict)
    current_overrides: dict = dataclasses.field(default_factory=dict)
    #: the inverters' trips (ev_plant.protection), as text, in time order; None: the plant
    #: had no protection on
    trips: tuple | None = None


def breakdown_slip_frequency(r_r_ohm: float, l_r_h: float, sigma: float) -> float:
    """omega_sl at the torque maximum of constant stator flux: R_r / (sigma L_r) (rad/s)."""
    return r_r_ohm / (sigma * l_r_h)


def breakdown_torque_n_m(psi_s_wb, pole_pairs: int, l_s_h: float, sigma: float):
    """The torque maximum of constant stator flux |psi_s| (N m): T(omega_sl) (module
    docstring) at omega_sl tau_r' = 1, T_max = 3/4 p (1 - sigma) psi_s^2 / (sigma L_s)."""
    return 0.75 * pole_pairs * (1.0 - sigma) * np.asarray(psi_s_wb) ** 2 / (sigma * l_s_h)


def run_figures(m, d) -> VmscRun:
    """The study's figures of one finished run, from its analysis (``m``, ``d``: the
    RunMetrics and RunData of its bag)."""
    plant = from_mapping(PlantParams, d.metadata['rig.plant'])
    ctl = d.metadata['rig.inverter_controller']
    scenario = d.metadata['rig.scenario']['name']
    strategy = ctl['dtc']['master_strategy']
    side = SIDE_OF.get(scenario, 'left')
    psi_ref = float(ctl['dtc']['flux_reference_wb'])
    psi_band = float(ctl['dtc']['flux_band_wb'])
    n = len(d.t_cmd)
    radii = np.array(plant.wheel_radii_m)
    err = (d.wheel_ref[:n] - d.wheel_speed[1:n + 1]) * radii * KM_PER_H_PER_M_PER_S
    rows = d.sample_tick < n
    s_tick = d.sample_tick[rows]
    vehicle = plant.sim.mechanics == 'vehicle'
    changes, times = {}, {}
    master = {}
    limited, overrides = {}, {}
    ts = plant.sim.ts_s
    for s in SIDES:
        law = d.law_state[s]
        if n and 'current_overrides' in law:
            limited[s] = float(law['torque_limited_periods'][n - 1]) * ts
            overrides[s] = int(law['current_overrides'][n - 1])
        count = law['master_changes'][:n]
        changes[s] = int(count[-1]) if n else 0
        at = np.flatnonzero(np.diff(np.r_[0.0, count]) > 0)
        times[s] = [round(float(d.t_plant[1 + i]), 6) for i in at[:CHANGE_TIMES_KEPT]]
        master[s] = law['master'][:n]
    wheels = []
    for i, w in enumerate(WHEEL_NAMES):
        s = next(sd for sd in SIDES if w in SIDE_WHEELS[sd])
        k = SIDE_WHEELS[s].index(w)
        motor = plant.motors[i]
        psi = d.sample(f'psi_s_wb_{w}')[rows]
        torque = d.sample(f'torque_n_m_{w}')[rows]
        magnetised = np.maximum.accumulate(psi >= psi_ref - psi_band) if psi.size \
            else psi.astype(bool)
        slave = (master[s][s_tick] != k) & magnetised
        e_t = (torque - d.torque_ref[s_tick, i])[magnetised]
        e_psi = (psi - psi_ref)[slave]
        # the stator flux angle's rate over each recorded tick, against the rotor's
        ang = np.unwrap(np.arctan2(d.sample(f'psi_s_beta_wb_{w}')[rows],
                                   d.sample(f'psi_s_alpha_wb_{w}')[rows]))
        t_s = d.sample('t_s')[rows]
        omega_m = d.sample(f'omega_m_rad_per_s_{w}')[rows]
        same_tick = np.diff(s_tick) == 0
        w_e = np.diff(ang)[same_tick] / np.diff(t_s)[same_tick]
        w_sl = w_e - motor.pole_pairs * omega_m[1:][same_tick]
        on = magnetised[1:][same_tick]
        w_b = breakdown_slip_frequency(motor.r_r_ohm, motor.l_r_h, motor.sigma)
        # a tick's mean slip frequency: the per-period rate carries the 20 kHz flux ripple
        ticks, w_sl_tick = _tick_means(w_sl[on], s_tick[1:][same_tick][on])
        beyond_s = _longest_run(ticks[np.abs(w_sl_tick) > w_b]) * plant.sim.tc_s
        # the torque the motor's flux can give at most, tick by tick, against the one asked
        f_ticks, psi_tick = _tick_means(psi[magnetised], s_tick[magnetised])
        short = breakdown_torque_n_m(psi_tick, motor.pole_pairs, motor.l_s_h, motor.sigma) \
            < np.abs(d.torque_ref[f_ticks, i])
        short_s = _longest_run(f_ticks[short]) * plant.sim.tc_s
        slip = float('nan')
        if vehicle:
            vx = d.state['vx_m_per_s'][1:n + 1]
            surface = radii[i] * d.wheel_speed[1:n + 1, i]
            v_floor = plant.vehicle.slip_speed_floor_m_per_s
            lam = (surface - vx) / np.maximum(np.maximum(np.abs(surface), np.abs(vx)), v_floor)
            slip = float(np.max(np.abs(lam))) if n else float('nan')
        wheels.append(WheelFigures(
            w, _rms(err[:, i]), float(np.max(np.abs(err[:, i]))) if n else float('nan'),
            float(np.mean(torque[magnetised])) if magnetised.any() else float('nan'),
            _rms(e_t), _extreme(psi[magnetised], np.min), _extreme(psi[magnetised], np.max),
            _rms(e_psi), slip, beyond_s >= PULL_OUT_S - 1e-9,
            _extreme(np.abs(w_sl_tick), np.max), w_b, beyond_s,
            _extreme(np.hypot(d.sample(f'i_s_alpha_a_{w}')[rows],
                              d.sample(f'i_s_beta_a_{w}')[rows]), np.max),
            _extreme(np.abs(torque), np.max), short_s, short_s >= PULL_OUT_S - 1e-9))
    e = m.energy
    return VmscRun(scenario, strategy, m.torque_controller, m.speed_controller, side, m.bag,
                   '', changes, times, tuple(wheels), m.energy_net_j / 3600.0,
                   m.energy_drawn_j / 3600.0, e.copper_loss_j / 3600.0, m.distance_m,
                   float(ctl['dtc'].get('current_limit_a', 0.0)), limited, overrides,
                   tuple(str(t) for t in m.trips) if plant.protection.enabled else None)


def _tick_means(values: np.ndarray, ticks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the ticks, the mean of ``values`` in each)."""
    uniq, inv = np.unique(ticks, return_inverse=True)
    if values.size == 0:
        return uniq, values
    return uniq, np.bincount(inv, weights=values) / np.bincount(inv)


def _longest_run(ticks: np.ndarray) -> int:
    """The most consecutive tick indices in the sorted ``ticks``."""
    if ticks.size == 0:
        return 0
    breaks = np.flatnonzero(np.diff(ticks) != 1)
    bounds = np.r_[-1, breaks, ticks.size - 1]
    return int(np.max(np.diff(bounds)))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float('nan')


def _extreme(x: np.ndarray, fn) -> float:
    return float(fn(x)) if x.size else float('nan')


def _why(w: WheelFigures) -> str:
    """Why a motor counts as out of control: 'slip', 'flux' or both."""
    return ', '.join(why for why, yes in (('slip', w.pulled_out), ('flux', w.flux_collapsed))
                     if yes)


def _f(x: float, spec: str) -> str:
    return 'n/a' if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _record(r: dict) -> VmscRun:
    return VmscRun(**{**r, 'wheels': tuple(WheelFigures(**w) for w in r['wheels'])})


class VmscReport(Report):
    """The study's table, records and plots (ev_rig.studies.sweep.Report) from each run's
    figures (run_figures, on the worker)."""

    def row(self, metrics, data, _metrics_json: dict) -> dict:
        return json.loads(json.dumps(dataclasses.asdict(run_figures(metrics, data)),
                                     default=float))

    def figures(self, sweep, results: list[dict]) -> list[dict] | None:
        return [r['report'] for r in results] or None

    def render(self, figures: list[dict]) -> str:
        """The study's table from its figures (vmsc.json's records; a published block)."""
        return table([_record(r) for r in figures])

    def write(self, sweep, results: list[dict], out_dir: Path, plots: bool = True
              ) -> tuple[str, list[Path]]:
        figures = self.figures(sweep, results)
        if figures is None:
            return 'vmsc: no run finished', []
        text = self.render(figures)
        files = [out_dir / 'table.md', out_dir / 'vmsc.json']
        files[0].write_text(text + '\n')
        files[1].write_text(json.dumps(figures, indent=1))
        if plots:
            files += write_plots([_record(r) for r in figures], out_dir)
        return text, files


REPORT = VmscReport()
render = REPORT.render


def sweep_document(scenarios: list[str], strategies: list[str], torque: str | None = None,
                   speed: str | None = None, controller_overlay: str | None = None,
                   plant_overlay: str | None = None) -> dict:
    """The study as a sweep file (ev_rig.studies.sweep): each scenario (by name) under each
    master strategy, an explicit run each; the bags kept with the scenario's own recording
    profile (the plots read them)."""
    base: dict = {}
    for key, value in (('torque_controller', torque), ('speed_controller', speed),
                       ('controller_overlays', controller_overlay),
                       ('plant_overlays', plant_overlay)):
        if value:
            base[key] = value
    return {'name': 'vmsc', 'base': base,
            'runs': [{'scenario': sc, 'master_strategy': st}
                     for sc in scenarios for st in strategies],
            'record': 'scenario', 'report': 'vmsc'}


def table(runs: list[VmscRun]) -> str:
    lines = ['Per scenario and master strategy. Speed error: rms of (reference - wheel speed) '
             'at each wheel, fl / fr / rl / rr. The motors of the side whose motors differ '
             '(front / rear): torque error T - T* rms, mean torque, |psi_s| least - largest '
             'once the motor has reached the flux band, the slave\'s flux error rms, largest '
             'rotor slip frequency of the ticks against the breakdown slip R_r / (sigma L_r) '
             'and the longest time past it, the largest stator current amplitude and |T|; out '
             'of control: a motor past the breakdown slip (slip) or with a flux too low for '
             'its torque reference (flux) for 50 ms or longer. Master changes per side, left '
             '/ right.', '',
             '| scenario | strategy | master changes L / R | speed error rms (km/h) | '
             'side | T - T* rms (N m) | mean T (N m) | abs(psi_s) range (Wb) | '
             'slave flux error rms (Wb) | slip freq max of breakdown (rad/s) (longest past, ms) | '
             'wheel slip max | peak abs(i_s) (A) | peak abs(T) (N m) | out of control | '
             'net (Wh) |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    limits = sorted({r.current_limit_a for r in runs if not r.error and r.current_limit_a})
    if limits:
        lines[0] += (f' Current limit {", ".join(f"{x:g}" for x in limits)} A: the time a '
                     'torque reference of the side was held at the law\'s limit (s) and the '
                     'vectors the limit overrode.')
        lines[2] += ' torque-limited (s) / overrides |'
        lines[3] += '---|'
    protected = any(r.trips is not None for r in runs if not r.error)
    if protected:
        lines[0] += (' Protection on (ev_plant.protection): each trip, the inverter, leg, '
                     'protection, time and the value that tripped it.')
        lines[2] += ' trips |'
        lines[3] += '---|'
    for r in runs:
        if r.error:
            lines.append(f'| {r.scenario} | {r.strategy} | failed: {r.error} |'
                         + ' |' * (12 + bool(limits) + protected))
            continue
        by = {w.wheel: w for w in r.wheels}
        fr = [by[w] for w in SIDE_WHEELS[r.side]]

        def pair(get, spec, fr=fr):
            return ' / '.join(_f(get(w), spec) for w in fr)
        pulled = [f'{w.wheel} ({_why(w)})' for w in r.wheels if w.pulled_out or w.flux_collapsed]
        lines.append(
            f'| {r.scenario} | {r.strategy} | {r.master_changes["left"]} / '
            f'{r.master_changes["right"]} | '
            + ' / '.join(_f(by[w].speed_error_rms_km_per_h, '.2f') for w in WHEEL_NAMES)
            + f' | {r.side} ({"/".join(SIDE_WHEELS[r.side])}) | '
            f'{pair(lambda w: w.torque_error_rms_n_m, ".1f")} | '
            f'{pair(lambda w: w.torque_mean_n_m, ".1f")} | '
            + ' / '.join(f'{_f(w.flux_min_wb, ".3f")}-{_f(w.flux_max_wb, ".3f")}' for w in fr)
            + f' | {pair(lambda w: w.flux_error_rms_as_slave_wb, ".4f")} | '
            + ' / '.join(f'{_f(w.slip_frequency_max_rad_per_s, ".0f")} of '
                         f'{_f(w.breakdown_slip_frequency_rad_per_s, ".0f")} '
                         f'({_f(1e3 * w.beyond_breakdown_longest_s, ".0f")})' for w in fr)
            + ' | '
            f'{pair(lambda w: w.slip_max, ".3f")} | '
            f'{pair(lambda w: w.current_peak_a, ".0f")} | '
            f'{pair(lambda w: w.torque_peak_n_m, ".0f")} | {", ".join(pulled) or "no"} | '
            f'{_f(r.energy_net_wh, ".2f")} |'
            + (f' {r.torque_limited_s.get(r.side, 0.0):.3f} / '
               f'{r.current_overrides.get(r.side, 0)} |' if limits else '')
            + (f' {"; ".join(r.trips or ()) or "none"} |' if protected else ''))
    return '\n'.join(lines)


def write_plots(runs: list[VmscRun], out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ev_rig.analysis.metrics import load_run
    files = []
    for scenario in dict.fromkeys(r.scenario for r in runs):
        ok = [r for r in runs if r.scenario == scenario and not r.error]
        if not ok:
            continue
        fig, axes = plt.subplots(len(ok), 2, figsize=(13, 2.6 * len(ok)), squeeze=False,
                                 sharex=True)
        for row, r in zip(axes, ok):
            d = load_run(r.bag)
            n = len(d.t_cmd)
            for w, style in zip(SIDE_WHEELS[r.side], ('-', '--')):
                i = WHEEL_NAMES.index(w)
                row[0].plot(d.t_plant[1:n + 1], d.wheel_torque[1:n + 1, i], style, lw=0.8,
                            label=f'{w} T')
                row[0].plot(d.t_cmd, d.torque_ref[:n, i], style, lw=0.8, color='k',
                            alpha=0.5, label=f'{w} T*')
                t_s = d.sample('t_s')[::d.samples.shape[0] // max(n, 1) or 1]
                psi = d.sample(f'psi_s_wb_{w}')[::d.samples.shape[0] // max(n, 1) or 1]
                row[1].plot(t_s, psi, style, lw=0.8, label=f'{w} |psi_s|')
            row[0].set_ylabel(f'{r.strategy}\ntorque (N m)')
            row[1].set_ylabel('flux (Wb)')
            row[0].legend(fontsize=7, ncol=4, loc='upper right')
            row[1].legend(fontsize=7, loc='lower right')
            row[1].set_title(f'{r.strategy}: {r.master_changes[r.side]} master changes on the '
                             f'{r.side} inverter', fontsize=9)
        for a in axes[-1]:
            a.set_xlabel('time (s)')
        fig.suptitle(f'{scenario}: the {ok[0].side} inverter\'s motors per master strategy')
        fig.tight_layout()
        path = out / f'{scenario}.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.vmsc', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--out', type=Path, default=Path('out/vmsc'))
    ap.add_argument('--long', action='store_true',
                    help='add scenario d (WLTC 3b; the study then takes ~5 min on 2 cores)')
    ap.add_argument('--scenarios', help='comma-separated letters (default: a,b,c; d with --long)')
    from ev_rig.cli import add
    add(ap, 'master-strategy', lists=True,
        defaults={'master-strategy': ','.join(MASTER_STRATEGIES)})
    add(ap, 'torque-controller', 'speed-controller', 'controller-overlay', 'plant-overlay')
    add_sweep_arguments(ap)
    args = ap.parse_args(argv)
    known = {**SCENARIOS, **LONG_SCENARIOS}
    try:
        letters = name_list(args.scenarios or ','.join([*SCENARIOS, *(LONG_SCENARIOS
                                                                    if args.long else ())]),
                         known, 'scenario(s)')
        strategies = name_list(args.master_strategy, MASTER_STRATEGIES,
                               'master strategy(ies)')
        for kind, value, names in (('torque', args.torque_controller, torque_controllers()),
                                   ('speed', args.speed_controller, speed_controllers())):
            if value is not None and value not in names:
                raise ConfigError(f'unknown {kind} controller {value!r}; known: '
                                  f'{", ".join(names)}')
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    doc = sweep_document([known[x][0] for x in letters], strategies, args.torque_controller,
                         args.speed_controller, args.controller_overlay, args.plant_overlay)
    from ev_rig.results import command_line
    return run_study(doc, args.out, args, command_line('python -m ev_rig.vmsc', argv))


if __name__ == '__main__':
    sys.exit(main())

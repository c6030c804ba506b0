"""PNG plots of an analysed run (matplotlib, no display needed)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ev_common.topics import SIDES, WHEEL_NAMES  # noqa: E402
from ev_common.units import KM_PER_H_PER_M_PER_S  # noqa: E402
from ev_driver.profiles import SpeedTrace, load_profile  # noqa: E402
from ev_rig.analysis.data import RunData, RunMetrics  # noqa: E402
from ev_rig.analysis.energy import gtr15_band  # noqa: E402

_COLORS = {'fl': 'tab:blue', 'fr': 'tab:orange', 'rl': 'tab:green', 'rr': 'tab:red'}


def _thin(x: np.ndarray, most: int = 20000) -> np.ndarray:
    """Every k-th point, at most ``most``: a 30 min run has 1.8 million ticks per line."""
    return x[::max(1, len(x) // most)]


def write_plots(m: RunMetrics, d: RunData, out_stem: Path, detail: RunData | None = None
                ) -> list[Path]:
    """The run's plots ``<out_stem>_*.png``: whole-run lines from ``d`` (the whole run, or
    every k-th tick of it: ev_rig.analysis.metrics.analyze_stream), the switching-period
    detail in ``d.detail_window_s`` from ``detail`` (its ticks at full resolution with their
    samples; default ``d``)."""
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    files = []
    detail = d if detail is None else detail
    t_samp = detail.sample('t_s')
    r_w = m.wheel_radius_m
    title = (f'{m.route}, {m.mechanics}, {m.torque_controller.upper()} + '
             f'{m.speed_controller.upper()}')

    def save(fig, name: str) -> None:
        path = Path(f'{out_stem}_{name}.png')
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    # 1. speeds against references
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    tp, tcm = _thin(d.t_plant), _thin(d.t_cmd)
    for i, w in enumerate(WHEEL_NAMES):
        a1.plot(tp, _thin(d.wheel_speed[:, i]), color=_COLORS[w], lw=1, label=f'{w}')
        a1.plot(tcm, _thin(d.wheel_ref[:, i]), color=_COLORS[w], lw=0.8, ls='--')
    a1.set_ylabel('wheel speed (rad/s)')
    a1.legend(ncol=4, fontsize=8, title='measured (solid), reference (dashed)',
              title_fontsize=8)
    v_ref = d.driver['speed_reference_m_per_s'] * KM_PER_H_PER_M_PER_S
    a2.plot(tcm, _thin(v_ref), 'k--', lw=1, label='driver reference')
    if m.mechanics == 'vehicle':
        a2.plot(tp, _thin(d.state['vx_m_per_s']) * KM_PER_H_PER_M_PER_S, 'k', lw=1,
                label='vehicle vx')
    else:
        a2.plot(tp, _thin(d.wheel_speed.mean(axis=1)) * r_w * KM_PER_H_PER_M_PER_S, 'k', lw=1,
                label='mean wheel surface speed')
    for a, b, _e in m.vehicle_speed_excursions:
        a2.axvspan(a, b, color='r', alpha=0.3, lw=0)
    a2.set_ylabel('speed (km/h)')
    a2.set_xlabel('time (s)')
    a2.legend(fontsize=8)
    save(fig, 'speed')

    # 1b. a drive cycle: the speed error inside the GTR 15 band (both relative to the trace)
    route = d.metadata.get('rig.scenario', {}).get('route')
    profile = load_profile(route) if route else None
    if isinstance(profile, SpeedTrace):
        t_end = d.t_plant[1:]
        v = (d.state['vx_m_per_s'] if m.mechanics == 'vehicle'
             else d.wheel_speed.mean(axis=1) * r_w)[1:]
        v_trace = np.interp(t_end, profile.time_s, profile.speed_m_per_s)
        lo, hi = gtr15_band(profile.time_s, profile.speed_m_per_s, t_end)
        fig, ax = plt.subplots(figsize=(9, 3.8))
        te = _thin(t_end)
        ax.fill_between(te, _thin(lo - v_trace) * KM_PER_H_PER_M_PER_S,
                        _thin(hi - v_trace) * KM_PER_H_PER_M_PER_S,
                        color='tab:green', alpha=0.2, lw=0, label='GTR 15 band')
        ax.plot(te, _thin(v - v_trace) * KM_PER_H_PER_M_PER_S, 'k', lw=0.6, label='v - v_trace')
        for a, b, _e in m.vehicle_speed_excursions:
            ax.axvspan(a, b, color='r', alpha=0.4, lw=0)
        for e in m.energy_by_phase[1:]:
            ax.axvline(e.t_start_s, color='k', lw=0.5, ls=':')
        ax.set_ylim(-8, 8)
        ax.set_xlabel('time (s)')
        ax.set_ylabel('speed error (km/h)')
        ax.legend(fontsize=8, loc='upper left',
                  title=f'{len(m.vehicle_speed_excursions)} excursion(s)', title_fontsize=8)
        save(fig, 'tolerance')

    # 2. torques: tick means against references, plus a per-period zoom
    t0, t1 = d.detail_window_s
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6))
    for i, w in enumerate(WHEEL_NAMES):
        a1.plot(tp, _thin(d.wheel_torque[:, i]), color=_COLORS[w], lw=0.8, label=w)
        a1.plot(tcm, _thin(d.torque_ref[:, i]), color=_COLORS[w], lw=0.6, ls='--')
    a1.set_ylabel('torque at tick ends (N m)')
    a1.legend(ncol=4, fontsize=8, title='electromagnetic (solid), reference (dashed)',
              title_fontsize=8)
    sel = (t_samp >= t0) & (t_samp < t1)
    w = 'fl'
    i = WHEEL_NAMES.index(w)
    ref = detail.torque_ref[np.minimum(detail.sample_tick, len(detail.t_cmd) - 1), i]
    a2.step(t_samp[sel], detail.sample(f'torque_n_m_{w}')[sel], where='post', lw=0.8,
            color=_COLORS[w], label=f'{w} per switching period')
    a2.plot(t_samp[sel], ref[sel], 'k', lw=0.8, label='reference')
    a2.fill_between(t_samp[sel], ref[sel] - m.torque_band_n_m, ref[sel] + m.torque_band_n_m,
                    color='k', alpha=0.15, label=f'+/-{m.torque_band_n_m} N m band')
    a2.set_xlabel('time (s)')
    a2.set_ylabel('torque (N m)')
    a2.legend(fontsize=8)
    save(fig, 'torque')

    # 3. stator flux locus (plant truth) over the zoom window's electrical turn(s)
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    sel = (t_samp >= t0 - 0.1) & (t_samp < t1)
    for w in ('fl', 'rl'):
        ax.plot(detail.sample(f'psi_s_alpha_wb_{w}')[sel],
                detail.sample(f'psi_s_beta_wb_{w}')[sel],
                lw=0.6, color=_COLORS[w], label=f'{w} (plant)')
    th = np.linspace(0, 2 * np.pi, 400)
    for r, ls in ((m.flux_reference_wb, '-'), (m.flux_reference_wb - 0.01, ':'),
                  (m.flux_reference_wb + 0.01, ':')):
        ax.plot(r * np.cos(th), r * np.sin(th), 'k', lw=0.6, ls=ls)
    ax.set_aspect('equal')
    ax.set_xlabel('psi_alpha (Wb)')
    ax.set_ylabel('psi_beta (Wb)')
    ax.legend(fontsize=8, title='left inverter; reference circle', title_fontsize=8)
    save(fig, 'flux_locus')

    # 4. electronic differential and steering
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    a1.plot(tcm, _thin(d.wheel_ref[:, 0]), label='left (fl, rl)')
    a1.plot(tcm, _thin(d.wheel_ref[:, 1]), label='right (fr, rr)')
    a1.set_ylabel('wheel speed ref (rad/s)')
    a1.legend(fontsize=8)
    a2.plot(tcm, np.degrees(_thin(d.driver['steering_angle_rad'])), label='steering (deg)')
    a2.plot(tcm, np.tan(_thin(d.driver['grade_rad'])) * 100, label='grade (%)')
    a2.set_xlabel('time (s)')
    a2.legend(fontsize=8)
    save(fig, 'differential')

    # 5. energy
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    st = d.state
    a1.plot(tp, _thin(st['terminal_energy_out_j'] - st['terminal_energy_in_j']) / 1e3,
            label='net from battery')
    for key, label in (('copper_loss_j', 'motor copper loss'),
                       ('road_work_j', 'road load work'),
                       ('kinetic_energy_j', 'kinetic energy'),
                       ('brake_loss_j', 'friction brakes'),
                       ('inverter_conduction_loss_j', 'inverter conduction loss'),
                       ('inverter_switching_loss_j', 'inverter switching loss'),
                       ('iron_loss_j', 'motor iron loss'),
                       ('battery_loss_j', 'battery loss')):
        if key in st:
            a1.plot(tp, _thin(st[key]) / 1e3, label=label)
    for e in m.energy_by_phase[1:]:
        a1.axvline(e.t_start_s, color='k', lw=0.5, ls=':')
    a1.set_ylabel('energy (kJ)')
    a1.legend(fontsize=8)
    a2.plot(tp, _thin(st['soc']) * 100)
    a2.set_ylabel('state of charge (%)')
    a2.set_xlabel('time (s)')
    save(fig, 'energy')

    # 5b. flux reference (the flux strategy's) and the estimated flux per side, and the loss
    # powers: d/dt of the /plant/state energies over 0.1 s blocks
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    n = len(d.t_cmd)
    for side, w, k in (('left', 'fl', 0), ('right', 'fr', 1)):
        a1.plot(tcm, _thin(d.flux_ref[:, WHEEL_NAMES.index(w)]), color=_COLORS[w], lw=1,
                ls='--', label=f'{side}: reference')
        for pos in ('front', 'rear'):
            if f'psi_wb_{pos}' not in d.law_state[side]:
                continue                # a law without DTC's estimator
            a1.plot(tcm, _thin(d.law_state[side][f'psi_wb_{pos}'][:n]), color=_COLORS[w],
                    lw=0.6, alpha=0.7 if pos == 'front' else 0.4,
                    label=f'{side} {pos}: estimated |psi_s|')
    a1.set_ylabel('stator flux (Wb)')
    a1.legend(fontsize=7, ncol=3, title=f'flux strategy: {m.flux_strategy}', title_fontsize=8)
    # rows 0.1 s apart (the rows may be every k-th tick's)
    dt_row = float(d.t_plant[1] - d.t_plant[0]) if len(d.t_plant) > 1 else 1.0
    block = max(1, int(round(0.1 / dt_row)))
    idx = np.arange(0, len(d.t_plant), block)
    for key, label in (('copper_loss_j', 'copper'), ('iron_loss_j', 'iron'),
                       ('inverter_conduction_loss_j', 'inverter conduction'),
                       ('inverter_switching_loss_j', 'inverter switching')):
        if key in st and len(idx) > 1 and np.any(st[key]):
            a2.plot(d.t_plant[idx[1:]], np.diff(st[key][idx]) / np.diff(d.t_plant[idx]),
                    lw=1, label=label)
    a2.set_ylabel('loss power, four motors (W)')
    a2.set_xlabel('time (s)')
    a2.legend(fontsize=8)
    save(fig, 'flux_losses')

    # 5c. the motors' temperatures (winding solid, rotor dashed) against the winding's limit
    if 'winding_temperature_degc_fl' in st:
        fig, ax = plt.subplots(figsize=(9, 3.8))
        for w in WHEEL_NAMES:
            ax.plot(_thin(d.t_plant), _thin(st[f'winding_temperature_degc_{w}']),
                    color=_COLORS[w], lw=1, label=f'{w} winding')
            ax.plot(_thin(d.t_plant), _thin(st[f'rotor_temperature_degc_{w}']),
                    color=_COLORS[w], lw=0.8, ls='--', label=f'{w} rotor')
        limit = d.metadata['rig.plant'].get('motor_thermal', {}).get('winding_limit_degc')
        if limit is not None:
            ax.axhline(float(limit), color='k', lw=0.8, ls=':', label='winding limit')
        ax.set_ylabel('temperature (C)')
        ax.set_xlabel('time (s)')
        ax.legend(fontsize=7, ncol=4)
        save(fig, 'temperatures')

    # 5d. the inverters' junctions (each leg's hotter IGBT solid, diode dashed) and heatsinks
    if m.junctions:
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
        for ax, side in zip(axes, SIDES):
            for leg, color in zip('abc', ('C0', 'C1', 'C2')):
                for dev, ls in (('igbt', '-'), ('diode', '--')):
                    ax.plot(_thin(d.t_plant),
                            _thin(st[f'{dev}_junction_temperature_degc_{side}_{leg}']),
                            color=color, lw=0.9, ls=ls,
                            label=f'{leg} {"IGBT" if dev == "igbt" else "diode"}')
            ax.plot(_thin(d.t_plant), _thin(st[f'heatsink_temperature_degc_{side}']),
                    color='k', lw=1, label='heatsink')
            limit = d.metadata['rig.plant'].get('inverter_thermal', {}).get(
                'junction_limit_degc')
            if limit is not None:
                ax.axhline(float(limit), color='k', lw=0.8, ls=':', label='junction limit')
            ax.set_title(f'{side} inverter', fontsize=9)
            ax.set_xlabel('time (s)')
        axes[0].set_ylabel('temperature (C)')
        axes[1].legend(fontsize=7, ncol=3)
        save(fig, 'junction_temperatures')

    if m.mechanics == 'vehicle':
        fig, ax = plt.subplots(figsize=(6, 5))
        ax.plot(_thin(st['x_m']), _thin(st['y_m']))
        ax.set_aspect('equal')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m, right)')
        ax.invert_yaxis()
        save(fig, 'trajectory')
    return files


def plot_lateness(figures: dict, path: Path) -> Path:
    """The histogram of a paced run's tick lateness (ev_common.pacing.Pacer.figures: counts
    per bin of HISTOGRAM_EDGES_MS), log-scaled counts as cyclictest's plots are, linear to
    1 ms and logarithmic to 10 ms, with the p50 / p99 / p99.9 / max lines and the overrun
    tolerance; the ticks later than 10 ms are counted in the title."""
    from ev_common.pacing import HISTOGRAM_EDGES_MS
    edges = np.array(HISTOGRAM_EDGES_MS[:-1])
    counts = np.array(figures['histogram_counts'])
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.stairs(counts[:-1], edges, fill=True, color='#4c72b0')
    # the limits before the log scale: a run whose every tick is beyond the last edge has
    # no count to autoscale on
    ax.set_ylim(0.8, 1.5 * max(1, int(counts.max())))
    ax.set_yscale('log')
    ax.set_xscale('symlog', linthresh=1.0)
    ax.set_xlim(0.0, edges[-1])
    for key, style in (('p50_ms', ':'), ('p99_ms', '--'), ('p999_ms', '-.'), ('max_ms', '-')):
        ax.axvline(min(figures[key], edges[-1]), color='k', ls=style, lw=0.8,
                   label=f'{key[:-3]} {figures[key]:.3f} ms')
    ax.axvline(figures['tolerance_ms'], color='#c44e52', lw=1.0,
               label=f'overrun tolerance {figures["tolerance_ms"]:g} ms '
                     f'({figures["overruns"]} of {figures["ticks"]} ticks beyond)')
    ax.set_title(f'{figures["ticks"]} paced ticks; {counts[-1]} later than {edges[-1]:g} ms',
                 fontsize=9)
    ax.set_xlabel('tick lateness: due time to output (ms)')
    ax.set_ylabel('ticks')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

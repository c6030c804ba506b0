"""Open-loop demo of the four-motor plant: a V/f start in both mechanics modes.

Both inverters run the open-loop V/f sigma-delta modulator (no speed or torque control yet; the
closed loop arrives with ev_controllers). Prints speeds, torque ripple, currents and the energy
ledger with its balance residual, and writes ``plant_demo.png`` and ``plant_demo_<mode>.npz``
(the per-switching-period samples) to ``--out``.

    python -m ev_plant.demo --out out/demo
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from ev_common.units import KM_PER_H_PER_M_PER_S
from ev_plant import laws
from ev_plant.layout import SAMPLE_FIELDS, SOC, WHEEL_NAMES
from ev_plant.params import PlantParams, load_plant_params
from ev_plant.plant import Plant, RoadInput, Samples

#: Scenarios: (mechanics, end frequency Hz, ramp s, total s). The car needs a slower ramp than
#: four bare rotors: the motors' pull-out torque limits its acceleration to ~1.5 m/s^2.
SCENARIOS = (('motor_only', 20.0, 1.0, 2.0), ('vehicle', 8.0, 5.0, 7.0))


@dataclasses.dataclass(frozen=True)
class DemoResult:
    mechanics: str
    samples: Samples
    plant: Plant
    wall_s: float


def run(params: PlantParams, mechanics: str, f_end_hz: float, ramp_s: float,
        duration_s: float, progress: bool = True) -> DemoResult:
    p = params.with_sim(mechanics=mechanics)
    plant = Plant(p)
    law_l = laws.vf_sigma_delta(0.0, f_end_hz, ramp_s, laws.RATED_VOLTS_PER_HZ, laws.BOOST_V,
                                p.sim.ts_s)
    law_r = law_l.copy()
    road = RoadInput.flat(p.tyre)
    n_ticks = int(round(duration_s / p.sim.tc_s))
    # the first tick loads the compiled kernel for this law pair: keep it out of the timing
    chunks = [plant.advance(law_l, law_r, road).array]
    n_ticks -= 1
    t0 = time.perf_counter()
    step = max(n_ticks // 20, 1)
    progress = progress and sys.stderr.isatty()  # a log gets the summary, not 20 \r lines
    for k in range(0, n_ticks, step):
        chunks.append(plant.advance(law_l, law_r, road, n_ticks=min(step, n_ticks - k)).array)
        if progress:
            el = time.perf_counter() - t0
            print(f'\r  {mechanics:<10} t = {plant.time_s:5.2f} / {duration_s:.2f} s  '
                  f'({plant.time_s / max(el, 1e-9):5.1f}x real time)', end='', file=sys.stderr)
    wall_s = time.perf_counter() - t0
    if progress:
        print(file=sys.stderr)
    return DemoResult(mechanics, Samples(np.concatenate(chunks)), plant, wall_s)


def report(res: DemoResult) -> str:
    s, plant = res.samples, res.plant
    t = s['t_s']
    tail = t >= t[-1] - 0.2
    lines = [f'== {res.mechanics}: {t[-1] + plant.params.sim.ts_s:.2f} s simulated in '
             f'{res.wall_s:.2f} s wall ({(t[-1]) / res.wall_s:.1f}x real time)',
             f'   vehicle speed {plant.vehicle_speed_m_per_s() * KM_PER_H_PER_M_PER_S:7.2f} km/h, '
             'distance '
             f'{plant.distance_m():8.2f} m, SOC {plant.state[SOC]:.5f}']
    lines.append(f'   {"wheel":<5} {"omega_m rad/s":>13} {"T mean N m":>11} {"T p-p N m":>10} '
                 f'{"|psi_s| Wb":>10} {"|i_s| max A":>11}')
    for w in WHEEL_NAMES:
        te = s[f'torque_n_m_{w}'][tail]
        i_mag = np.hypot(s[f'i_s_alpha_a_{w}'], s[f'i_s_beta_a_{w}'])
        lines.append(f'   {w:<5} {s[f"omega_m_rad_per_s_{w}"][-1]:13.2f} {te.mean():11.2f} '
                     f'{np.ptp(te):10.2f} {s[f"psi_s_wb_{w}"][tail].mean():10.3f} '
                     f'{i_mag.max():11.1f}')
    led = plant.energy_ledger()
    lines.append('   energy (kJ): battery chemistry {:.2f} = battery loss {:.2f} + copper {:.2f} '
                 '+ friction {:.2f} + road {:.2f} + tyre {:.2f} + magnetic {:.2f} + kinetic {:.2f}'
                 .format(*(v / 1e3 for v in (led.chemical_j, led.battery_loss_j, led.copper_j,
                                             led.friction_j, led.road_j, led.tyre_j,
                                             led.delta_magnetic_j, led.delta_kinetic_j))))
    lines.append(f'   balance residual {led.residual_j:.3e} J '
                 f'({led.residual_j / max(abs(led.chemical_j), 1e-12):.1e} of the battery energy)')
    return '\n'.join(lines)


def plot(results: list[DemoResult], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 4, figsize=(17, 4.2 * len(results)), squeeze=False)
    for row, res in zip(axes, results):
        s = res.samples
        t = s['t_s']
        r_w = res.plant.params.vehicle.wheel_radius_m
        for w in WHEEL_NAMES:
            row[0].plot(t, s[f'omega_m_rad_per_s_{w}'] / res.plant.params.vehicle.gear_ratio
                        * r_w * KM_PER_H_PER_M_PER_S, label=w)
            row[1].plot(t, s[f'torque_n_m_{w}'], lw=0.3, label=w)
        row[0].set(title=f'{res.mechanics}: wheel surface speed', xlabel='t (s)',
                   ylabel='km/h')
        row[1].set(title='electromagnetic torque (per switching period)', xlabel='t (s)',
                   ylabel='N m')
        row[2].plot(t, s['i_dc_mean_a_left'], lw=0.5, label='left')
        row[2].plot(t, s['i_dc_mean_a_right'], lw=0.5, label='right')
        row[2].set(title='inverter DC current (period mean)', xlabel='t (s)', ylabel='A')
        last = t >= t[-1] - 0.2
        row[3].plot(s['psi_s_alpha_wb_fl'][last], s['psi_s_beta_wb_fl'][last], lw=0.5)
        row[3].set(title='stator flux locus, fl, last 0.2 s', xlabel='psi alpha (Wb)',
                   ylabel='psi beta (Wb)', aspect='equal')
        for ax in row[:3]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--params', default=None, help='plant params file (default: ros2_ws/config)')
    ap.add_argument('--out', default='out/demo', help='directory for the plot and samples')
    args = ap.parse_args(argv)
    params = load_plant_params(args.params)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print('open-loop demo: V/f start of all four motors (no closed-loop control yet)')
    results = []
    for mechanics, f_end, ramp, duration in SCENARIOS:
        res = run(params, mechanics, f_end, ramp, duration)
        results.append(res)
        print(report(res))
        np.savez_compressed(out / f'plant_demo_{mechanics}.npz', samples=res.samples.array,
                            fields=np.array([name for name, _ in SAMPLE_FIELDS]))
    plot(results, out / 'plant_demo.png')
    print(f'wrote {out / "plant_demo.png"} and the samples (.npz)')
    sync_kmh = 2 * math.pi * SCENARIOS[0][1] / params.motor.pole_pairs \
        * params.vehicle.wheel_radius_m * KM_PER_H_PER_M_PER_S
    print(f'(motor_only ends near the 20 Hz synchronous wheel speed, {sync_kmh:.1f} km/h, less '
          'the slip that carries the road load)')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""What an FMU costs as a controller (ev_controllers.fmu): the example units of examples/fmu
(built here with the system C compiler) against the rig's own controllers.

Prints, each the median of ``--rounds`` rounds of ``--steps`` calls: microseconds per control
tick of the ``fmu`` speed loop (pi_speed) against the rig's PI stepped from Python and
compiled; microseconds per switching period of the ``fmu_law`` switching law (six_step)
against the rig's DTC law, both called from Python as a controller node in switching mode
calls its law; and the composed runner's real-time factor on the paper route with the rig's PI
(compiled into its tick) and with the FMU (a Python call per tick). No assertion.

    .venv/bin/python benchmarks/fmu_benchmark.py [--steps 20000] [--rounds 5] [--seconds 2]
"""
from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _cpu() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def _per_call_us(call, calls: int) -> float:
    t0 = time.perf_counter()
    for k in range(calls):
        call(k)
    return (time.perf_counter() - t0) / calls * 1e6


def _per_step_us(step, steps: int) -> float:
    t0 = time.perf_counter()
    for k in range(steps):
        step(50.0 + (k % 7), 49.0)
    return (time.perf_counter() - t0) / steps * 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--steps', type=int, default=20000)
    ap.add_argument('--rounds', type=int, default=5)
    ap.add_argument('--seconds', type=float, default=2.0, help='simulated s of the route runs')
    args = ap.parse_args(argv)
    from ev_common.switching import MS_T, MS_VDC, N_MEAS
    from ev_controllers.dtc import dtc
    from ev_controllers.fmu import FmuLaw, FmuParams, FmuSpeedLoop
    from ev_controllers.params import default_controllers_files, load_inverter_controller_params
    from ev_controllers.speed import SpeedPi
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run([sys.executable, str(ROOT / 'examples' / 'fmu' / 'build_fmu.py'),
                        'pi_speed', str(tmp / 'pi_speed.fmu')], check=True, capture_output=True)
        p = load_inverter_controller_params(default_controllers_files('motor_only'))
        mapping = tmp / 'map.yaml'
        mapping.write_text(yaml.safe_dump({
            'fmu': 'pi_speed.fmu', 'reference': 'omega_ref_rad_per_s',
            'measurement': 'omega_rad_per_s', 'output': 'torque_ref_n_m',
            'torque_limit_n_m': p.speed_pi.torque_limit_n_m,
            'parameters': {'kp': p.speed_pi.kp_n_m_s_per_rad, 'ki': p.speed_pi.ki_n_m_per_rad,
                           'torque_limit_n_m': p.speed_pi.torque_limit_n_m,
                           'lower_limit_n_m': -p.speed_pi.torque_limit_n_m}}))
        with_fmu = dataclasses.replace(p, speed_controller='fmu',
                                       plugins={'fmu': FmuParams(str(mapping))})
        pi = SpeedPi(p.speed_pi, 1e-3)
        loop = pi.compiled()

        def compiled(r, w):
            return loop.fn(loop.state, loop.params, loop.table, r, w)
        fmu = FmuSpeedLoop(with_fmu, 1e-3)
        loops = {'fmu': fmu.step, 'pi (python step)': pi.step, 'pi (compiled fn)': compiled}
        for step in loops.values():
            _per_step_us(step, 100)                 # compiled, warm
        us = {name: statistics.median(_per_step_us(step, args.steps)
                                      for _ in range(args.rounds))
              for name, step in loops.items()}
        print(f'host: {_cpu()}, Python {platform.python_version()}')
        for name, value in us.items():
            print(f'{name:>18}: {value:7.2f} us per step ({value / us["fmu"]:.2f} x the fmu)')
        # the switching law: the six-step unit called as the controller node calls a law, once
        # per switching period, against the rig's DTC law called the same way
        subprocess.run([sys.executable, str(ROOT / 'examples' / 'fmu' / 'build_fmu.py'),
                        'six_step', str(tmp / 'six_step.fmu')], check=True, capture_output=True)
        law_map = tmp / 'six_step.map.yaml'
        law_map.write_text(yaml.safe_dump({
            'fmu': 'six_step.fmu', 'outputs': ['s_a', 's_b', 's_c'],
            'inputs': {'t_s': 't_s', 'torque_ref_n_m': 'torque_reference_n_m_front'}}))
        fmu_law = FmuLaw(str(law_map), 5e-5)
        dtc_law = dtc(p.dtc, 5e-5)
        meas = np.zeros(N_MEAS)
        meas[MS_VDC] = 400.0
        out = np.zeros(3, dtype=np.int64)
        laws = {'fmu_law': (fmu_law, np.zeros(1), np.zeros(3), np.zeros(0)),
                'dtc (compiled, called from Python)': (dtc_law.fn, dtc_law.state,
                                                       dtc_law.params, dtc_law.table)}
        law_us = {}
        for name, (fn, state, params, table) in laws.items():
            def call(k, fn=fn, state=state, params=params, table=table):
                meas[MS_T] = k * 5e-5
                fn(state, params, table, meas, out)
            call(0)
            law_us[name] = statistics.median(_per_call_us(call, args.steps)
                                             for _ in range(args.rounds))
        for name, value in law_us.items():
            print(f'{name:>34}: {value:7.2f} us per switching period '
                  f'({2 * value * 1e-6 / 5e-5:.2f} s per simulated s for two inverters)')
        overlay = tmp / 'fmu.controllers.yaml'
        overlay.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
            'plugins': {'fmu': {'mapping_file': str(mapping)}}}}}))
        factors = {}
        for name, fields in (('pi', {'speed_controller': 'pi'}),
                             ('fmu', {'speed_controller': 'fmu',
                                      'controller_overlays': str(overlay)})):
            # a short run first: whatever compiles lazily does so there, not in the figure
            run(resolve(Scenario(duration_s=0.05, **fields)), tmp / 'warm.mcap', progress=False)
            r = resolve(Scenario(duration_s=args.seconds, **fields))
            result = run(r, tmp / f'{name}.mcap', progress=False)
            factors[name] = result.real_time_factor
            print(f'composed runner, paper route {args.seconds:g} s, {name}: '
                  f'{result.real_time_factor:.2f}x real time')
        print(f'runner with the fmu / with the pi: {factors["fmu"] / factors["pi"]:.2f} '
              '(real-time factors)')
    return 0


if __name__ == '__main__':
    sys.exit(main())

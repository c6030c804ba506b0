"""Command line of the composed runner: ``python -m ev_rig.run [options]``.

Runs one scenario end to end in one process, records it to MCAP and prints where the bag is;
``--analyze`` then prints the metrics summary and writes the plots (``python -m ev_rig.analyze``
does the same for any bag later).
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from ev_common.config import ConfigError
from ev_common.plugins import require_hostable
from ev_common.topics import TOPICS
from ev_rig.cli import add
from ev_rig.compose.runner import MID_RUN_FAULTS, run
from ev_rig.compose.scenario import (
    RECORDING,
    Scenario,
    default_bag_path,
    load_scenario,
    parse_window,
    resolve,
)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.run', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    add(ap, 'scenario', 'route', 'mechanics', 'torque-controller', 'speed-controller',
        'master-strategy', 'duration', 'plant-params', 'plant-overlay', 'controller-params',
        'controller-overlay')
    ap.add_argument('--out', type=Path, help='bag path (.mcap) or directory (default: out/)')
    ap.add_argument('--compression', default='zstd', choices=('zstd', 'lz4', 'none'))
    ap.add_argument('--record', choices=tuple(RECORDING),
                    help='what of the per-switching-period samples to keep: '
                         + '; '.join(f'{k}: {v}' for k, v in RECORDING.items()))
    ap.add_argument('--sample-window', action='append', default=[], type=parse_window,
                    metavar='START:END',
                    help='a window (s) of the windows profile; repeatable (default: 1 s every '
                         '60 s from 30 s)')
    ap.add_argument('--analyze', action='store_true',
                    help='print the metrics summary and write plots next to the bag')
    ap.add_argument('--quiet', action='store_true', help='no progress display')
    add(ap, 'live')
    ap.add_argument('--real-time', action='store_true',
                    help='pace the run at real time (a live SIL view; default: as fast as it '
                         'goes)')
    return ap


def _pacer(tc_s: float):
    """``on_tick`` that holds tick k until t_0 + (k + 1) Tc of wall time (ev_common.pacing)."""
    from ev_common.pacing import Pacer
    pacer = Pacer(tc_s, 2e-4)

    def on_tick(k: int) -> None:
        if k == 0:              # after the compilation, at the first tick's end
            pacer.start()
        pacer.wait(k + 1)
    return on_tick


def _sigterm(_signum, _frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        base = load_scenario(args.scenario) if args.scenario else Scenario()
        scenario = base.replace(route=args.route, mechanics=args.mechanics,
                                torque_controller=args.torque_controller,
                                speed_controller=args.speed_controller,
                                master_strategy=args.master_strategy, duration_s=args.duration,
                                plant_params_file=args.plant_params,
                                controllers_file=args.controller_params,
                                controller_overlays=args.controller_overlay,
                                recording=args.record,
                                sample_windows_s=tuple(args.sample_window) or None
                                ).with_plant_overlay(args.plant_overlay)
        resolved = resolve(scenario)
        require_hostable(resolved.controller.torque_controller, 'tick')
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    out = args.out or Path('out')
    bag_path = out if out.suffix == '.mcap' else default_bag_path(resolved, out)
    try:
        bag_path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f'error: cannot create the bag\'s folder {bag_path.parent}: {exc.strerror}',
              file=sys.stderr)
        return 2
    live = None
    if args.live is not None:
        from ev_rig.graph.live import LiveView, parse_live
        try:
            live = LiveView(TOPICS, *parse_live(args.live))
        except (OSError, ValueError) as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        print(f'live view: open {live.url} in Foxglove (layout docs/foxglove/ev_rig.json)',
              file=sys.stderr)
    on_tick = _pacer(resolved.plant.sim.tc_s) if args.real_time else None
    signal.signal(signal.SIGTERM, _sigterm)
    try:
        result = run(resolved, bag_path, progress=not args.quiet, compression=args.compression,
                     live=live, on_tick=on_tick)
    except KeyboardInterrupt:   # while the laws compiled: no tick was run, no bag written
        print('interrupted before the first tick; no bag written', file=sys.stderr)
        return 130
    except MID_RUN_FAULTS as exc:
        held = (f'the bag {bag_path} holds the run up to it, marked incomplete'
                if bag_path.is_file() else 'no bag written')
        print(f'fault: {exc}; {held}', file=sys.stderr)
        return 3
    except OSError as exc:      # the bag cannot be written on: a full disk, a lost mount
        print(f'error: {_write_failure(bag_path, exc)}', file=sys.stderr)
        return 3
    finally:
        if live is not None:
            live.close()
    status = 'interrupted' if result.interrupted else (
        'stopped by a trip' if result.stopped_by_trip else 'done')
    size_mb = result.bag_path.stat().st_size / 1e6
    print(f'{status}: {result.sim_time_s:.3f} s simulated in {result.wall_time_s:.2f} s '
          f'({result.real_time_factor:.1f}x real time, after {result.compile_s:.1f} s of '
          f'compilation); bag: {result.bag_path} ({size_mb:.1f} MB, recording '
          f'{resolved.recording})')
    for event in result.trips:
        print(f'trip: {event}')
    if args.analyze:
        from ev_rig.analysis.report import analyze_and_report
        analyze_and_report(result.bag_path)
    return 130 if result.interrupted else 0


def _write_failure(bag_path: Path, exc: OSError) -> str:
    """What a failed bag write says: the bag, the system's reason (the first error with one
    in the chain: the MCAP writer's thread wraps it) and where the records written so far are,
    with the command that recovers every complete one."""
    cause = exc
    while cause is not None and not getattr(cause, 'strerror', None):
        cause = cause.__cause__
    why = cause.strerror if cause is not None else str(exc)
    partial = bag_path.with_name(bag_path.name + '.partial')
    text = f'cannot write the bag {bag_path}: {why}'
    if partial.exists():
        text += (f'; the run stopped, what was written is in {partial} (python -m '
                 f'ev_rig.analyze {partial} --salvage recovers its complete records, given '
                 'room beside it)')
    return text


if __name__ == '__main__':
    sys.exit(main())

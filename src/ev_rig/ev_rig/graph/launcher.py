"""Start the whole ROS graph for a scenario, wait for the run, stop everything, analyse.

    python -m ev_rig.graph [--route paper_route] [--mechanics ...] [--duration S]
                           [--out out/graph.mcap] [--no-analyze]

(``ros2_ws/run_graph.sh`` calls this.) Each node is its own process, started through its
script in ros2_ws/nodes/ with the parameter files of ros2_ws/config/. The plant is started
last and is the time master; when it exits (run complete or a fault) every other process
this launcher started is stopped (SIGINT, then SIGKILL after a grace period), the recorder's
completeness check is reported and the bag is analysed. Only processes started here are
signalled. DDS stays on this machine (scripts/env.sh), and each run has its own domain
(ev_common.domain: the environment's unless another run holds it), so two runs never mix.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from ev_common import realtime, shm
from ev_common.domain import reserve_domain
from ev_common.node_process import (
    EXIT_STATUS_MARK,
    EXIT_STOPPED,
    FAULT_ENV,
    HEARTBEAT_PARAM,
    RUN_END_PARAM,
    Heartbeat,
    InjectedFault,
)
from ev_common.plugins import require_hostable
from ev_rig.compose.scenario import RECORDING, parse_window

ROOT = Path(__file__).resolve().parents[4]
NODES = ROOT / 'ros2_ws' / 'nodes'


#: Wall seconds without the plant's heartbeat after which a run is stopped: while it steps, and
#: before its first step (the nodes' discovery and the kernels' compilation, minutes with a
#: cold cache on a loaded machine).
STALL_TIMEOUT_S = 60.0
START_STALL_S = 600.0
#: The plant's heartbeat file, in the run's log folder.
HEARTBEAT_FILE = 'plant.heartbeat'
#: The plant's lateness figures of a paced run, in the run's log folder (JSON).
PACING_REPORT = 'pacing.json'


def _start(script: str, args: list[str], env: dict, log_dir: Path, log_name: str = '',
           faults: tuple[InjectedFault, ...] = (), rt: tuple = ()) -> subprocess.Popen:
    """Start a node's script; ``rt``: (measures, refused, cpus) of a paced run, whose
    scheduling class and affinity the process gets before its script runs
    (ev_common.realtime.node_setup)."""
    name = log_name or script
    log = (log_dir / f'{name}.log').open('w')
    env = dict(env, **{FAULT_ENV: f.encode() for f in faults if f.node == name})
    setup = realtime.node_setup(name, *rt) if rt else None
    return subprocess.Popen(['bash', str(NODES / f'{script}.sh'), *args], stdout=log,
                            stderr=subprocess.STDOUT, env=env, start_new_session=True,
                            preexec_fn=setup)


def _real_time_measures(measures: realtime.RealTimeMeasures, env: dict) -> tuple:
    """Probe the measures a run asks for (ev_common.realtime.probe), say which the system
    refuses and why (the run goes on without them), and put the nodes' part into ``env``.
    Returns ``rt`` for :func:`_start` (empty when none is asked for)."""
    if not measures.names():
        return ()
    cpus = frozenset(os.sched_getaffinity(0))
    refused = realtime.probe(measures, cpus)
    for name, why in refused.items():
        if why:
            print(f'graph: real-time measure {name} refused: {why}; the run goes on paced '
                  'without it', file=sys.stderr)
    env.update(realtime.node_env(measures, refused))
    return measures, refused, cpus


def real_time_report(log_dir: Path) -> dict[str, dict]:
    """Per node of a finished run, the scheduling it logged as it started
    (ev_common.realtime.granted: policy, priority, cpus, locked_kb); nodes that logged none
    (a run without measures) are left out."""
    out = {}
    for name in NODE_LOGS:
        log = log_dir / f'{name}.log'
        got = realtime.granted(log.read_text(errors='replace')) if log.is_file() else None
        if got is not None:
            out[name] = got
    return out


def _stop(procs: dict[str, subprocess.Popen], grace_s: float = 10.0) -> None:
    """Stop the plant first, so that the stepping ends at once (it waits, at most 0.5 s, for
    its readers to acknowledge what it published: a publisher that exits takes its
    unacknowledged messages with it); then the recorder, which drains what the others, still
    alive, published; then the rest. Each group gets ``grace_s`` before SIGKILL."""
    groups = [[n for n in ('plant',) if n in procs], [n for n in ('recorder',) if n in procs],
              [n for n in procs if n not in ('plant', 'recorder')]]
    for group in groups:
        for name in group:
            if procs[name].poll() is None:
                os.killpg(procs[name].pid, signal.SIGINT)
                # a frozen node (SIGSTOP: an injected fault) takes its SIGINT once continued
                os.killpg(procs[name].pid, signal.SIGCONT)
        deadline = time.monotonic() + grace_s
        for name in group:
            p = procs[name]
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def _overrides(**values) -> list[str]:
    """``-p key:=value`` ROS arguments of the values that are set."""
    return [a for k, v in values.items() if v for a in ('-p', f'{k}:={v}')]


def run_graph(route: str, mechanics: str | None, duration_s: float | None, bag: Path,
              log_dir: Path, plant_params: str | None = None,
              controller_params: str | None = None, recorder_delay_s: float = 0.0,
              step_timeout_s: float = 1.0,
              on_running: Callable[[dict[str, subprocess.Popen]], None] | None = None,
              exchange: str = 'tick', torque_controller: str | None = None,
              speed_controller: str | None = None, recording: str = 'auto',
              sample_windows_s: tuple[tuple[float, float], ...] = (),
              master_strategy: str | None = None, name: str = '',
              description: str = '', real_time: bool = False, live: str = '',
              controller_overlays: str | None = None,
              faults: tuple[InjectedFault, ...] = (),
              measures: realtime.RealTimeMeasures | None = None,
              dds_profile: str | Path | None = None,
              recorder_history_depth: int = 0, relay: bool = True,
              stall_timeout_s: float = STALL_TIMEOUT_S) -> dict[str, int]:
    """Run the graph; returns every process's exit code (plant, recorder, ...).

    ``step_timeout_s``: how long the plant waits for a step's commands before it stops the run
    naming the silent node (1 s: a dead node stops the run about 1 s after it died).
    ``on_running(procs)`` is called once when the plant has started stepping (tests inject
    faults with it).
    ``torque_controller`` / ``speed_controller``: overrides of the controllers file for both
    inverter controllers (each node also takes them as its own parameters, so one inverter can
    run another controller than the other: the plant hosts whichever law a command names).
    ``plant_params``: the plant's parameter files, ``os.pathsep``-separated and layered (a
    scenario's overlays); ``controller_overlays``: controller files layered over
    ``controller_params`` or the defaults. ``master_strategy``: override of the controllers'
    (dtc section).
    ``name``, ``description``: the scenario's, for the bag's metadata. ``real_time``: the plant
    paces the run at real time (ev_common.pacing) and counts the ticks that start late.
    ``measures``: the real-time measures (ev_common.realtime.RealTimeMeasures; default: its
    defaults for a paced run, none otherwise), each probed first and reported where refused.
    ``live``: ``[HOST:]PORT`` on which the recorder streams what it records to Foxglove
    (ev_rig.graph.live); empty: no live view. ``faults``: at most one per node
    (ev_common.node_process.InjectedFault), armed in that node's environment.
    ``dds_profile``: a Fast DDS XML profiles file for every node (:func:`dds_profile_env`; the
    rig's are in ros2_ws/config/dds, measured in docs/graph.md); None: rmw_fastrtps's
    localhost transports.
    ``recorder_history_depth``: the recorder's subscriptions' history (0: keep all).
    ``relay``: the plant passes the loop's messages to the recorder once per vehicle period
    (/plant/exchange, ev_common.topics.RELAYED_TOPICS); False: the recorder subscribes to the
    loop's topics itself (three more takes per tick; docs/graph.md measures both).
    ``stall_timeout_s``: a plant that makes no progress for this long (its heartbeat file,
    ev_common.node_process.Heartbeat, unchanged: a frozen or livelocked process) is killed and
    the run stopped, saying so; before its first step it has START_STALL_S (its kernels
    compile)."""
    from ev_rig.compose.scenario import Scenario, resolve
    faulty = [f.node for f in faults]
    if len(set(faulty)) != len(faulty):
        raise ValueError(f'faults: at most one per node, got {faulty}')
    r = resolve(Scenario(route=route, mechanics=mechanics, duration_s=duration_s,
                         torque_controller=torque_controller, speed_controller=speed_controller,
                         master_strategy=master_strategy,
                         plant_params_file=plant_params, controllers_file=controller_params,
                         controller_overlays=controller_overlays,
                         recording=recording, sample_windows_s=sample_windows_s, name=name,
                         description=description))
    require_hostable(r.controller.torque_controller, exchange)
    sim = r.plant.sim
    log_dir.mkdir(parents=True, exist_ok=True)
    bag.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.pop(FAULT_ENV, None)        # armed only where ``faults`` names a node
    if dds_profile is not None:
        env.update(dds_profile_env(dds_profile))
    # this run's own DDS domain, held until it ends: two runs never read each other's topics
    lease = reserve_domain()
    env['ROS_DOMAIN_ID'] = str(lease.domain_id)
    if str(lease.domain_id) != os.environ.get('ROS_DOMAIN_ID', '0'):
        print(f'graph: DDS domain {os.environ.get("ROS_DOMAIN_ID", "0")} is held by another run '
              f'of the rig; this run uses domain {lease.domain_id}', file=sys.stderr)
    (log_dir / 'domain').write_text(f'{lease.domain_id}\n')
    # every node stops when this process dies, even by kill -9 (ev_common.ros)
    env['RIG_LAUNCHER_PID'] = str(os.getpid())
    env['RIG_PLANT_PARAMS'] = plant_params or str(ROOT / 'ros2_ws' / 'config' / 'plant.yaml')
    # the layered controller files of the mechanics mode, for every node that reads them
    env['RIG_CONTROLLER_PARAMS'] = r.controllers_files
    procs: dict[str, subprocess.Popen] = {}
    interrupted = False
    # Fast DDS's shared-memory files before the run: those the run leaves (a node killed by a
    # signal it cannot handle) are removed when every node has stopped; by this process, or, if
    # it is killed, by the nodes as they exit (ev_common.ros.clean_up_after_launcher)
    shm_before = shm.fastdds_files()
    (log_dir / 'shm_before').write_text(''.join(f'{name}\n' for name in sorted(shm_before)))
    env[shm.BEFORE_ENV] = str(log_dir / 'shm_before')
    if measures is None:
        measures = realtime.RealTimeMeasures() if real_time else realtime.RealTimeMeasures.none()
    rt = _real_time_measures(measures, env)
    # the plant's and the recorder's, which must agree
    relay_arg = f'relay:={str(bool(relay)).lower()}'
    try:
        rec = ['-p', f'bag:={bag}', '-p', f'route:={route}', '-p', f'duration_s:={r.duration_s}',
               '-p', f'delay_per_message_s:={recorder_delay_s}', '-p', f'recording:={recording}',
               '-p', f'history_depth:={int(recorder_history_depth)}',
               '-p', relay_arg]
        if sample_windows_s:
            flat = ', '.join(f'{float(x)!r}' for w in sample_windows_s for x in w)
            rec += ['-p', f'sample_windows_s:=[{flat}]']
        # the controllers' overrides (their own parameters) and the recorder's (metadata)
        selection = _overrides(torque_controller=torque_controller,
                               speed_controller=speed_controller,
                               **{'dtc.master_strategy': master_strategy})
        rec += _overrides(mechanics=mechanics, plant_params_file=plant_params,
                          controllers_file=controller_params,
                          controller_overlays=controller_overlays,
                          torque_controller=torque_controller,
                          speed_controller=speed_controller, master_strategy=master_strategy,
                          scenario_name=name, scenario_description=description)
        # the plant's lateness figures, which the recorder puts into rig.pacing at its close
        pacing_report = log_dir / PACING_REPORT
        pacing_report.unlink(missing_ok=True)       # an earlier run's, in a reused folder
        if real_time:
            rec += ['-p', 'real_time:=true', '-p', f'pacing_report_file:={pacing_report}']
        if rt:
            # a JSON string, quoted for ROS's YAML reading of a parameter's value
            text = json.dumps({'asked': list(measures.names()), 'priority': measures.priority,
                               'refused': {k: v for k, v in rt[1].items() if v}})
            rec += ['-p', "real_time_measures:='" + text.replace("'", "''") + "'"]
        if live:
            rec += ['-p', f'live:={live}']
        procs['recorder'] = _start('recorder', rec, env, log_dir, rt=rt)
        # the run's end: a node stopped before it has served its last step exits 4
        end = ['-p', f'{RUN_END_PARAM}:={r.duration_s!r}', '-p', f'tv_s:={sim.tv_s}']
        procs['driver'] = _start('driver', ['-p', f'route:={route}', *end], env, log_dir,
                                  faults=faults, rt=rt)
        procs['differential'] = _start('differential', end, env, log_dir, faults=faults, rt=rt)
        for side in ('left', 'right'):
            procs[f'inverter_controller_{side}'] = _start('inverter_controller', [
                side, *end, '-p', f'tc_s:={sim.tc_s}',
                '-p', f'ts_s:={sim.ts_s}',
                '-p', f'exchange:={exchange}', *selection], env, log_dir,
                f'inverter_controller_{side}', faults, rt)
        plant_args = ['-p', f'duration_s:={r.duration_s}',
                      '-p', f'step_timeout_s:={step_timeout_s}', '-p', f'exchange:={exchange}',
                      '-p', relay_arg]
        if mechanics:
            plant_args += ['-p', f'sim.mechanics:={mechanics}']
        plant_args += ['-p', f'controllers_file:={r.controllers_files}']
        if torque_controller:       # the law it compiles before the first step
            plant_args += ['-p', f'torque_controller:={torque_controller}']
        if real_time:
            plant_args += ['-p', 'real_time:=true', '-p', f'pacing_report_file:={pacing_report}']
        heartbeat = Heartbeat(log_dir / HEARTBEAT_FILE)
        heartbeat.path.touch()              # the plant's start counts from now
        plant_args += ['-p', f'{HEARTBEAT_PARAM}:={heartbeat.path}']
        procs['plant'] = _start('plant', plant_args, env, log_dir, faults=faults, rt=rt)
        plant_log = log_dir / 'plant.log'
        _wait_for_plant(procs, plant_log, on_running, step_timeout_s,
                        (heartbeat, stall_timeout_s))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        _stop(procs)
        lease.release()
        removed = shm.remove_stale(shm_before)
        if removed:
            print(f'graph: removed {len(removed)} shared-memory file(s) of this run\'s nodes '
                  'from /dev/shm (a node that was killed could not)', file=sys.stderr)
    codes = {n: _status(n, p.returncode, log_dir) for n, p in procs.items()}
    if interrupted:
        raise GraphInterrupted(codes)
    return codes


def dds_profile_env(path: str | Path) -> dict[str, str]:
    """The environment that gives every node the Fast DDS XML profiles file ``path``: its
    default participant profile applies to each node's participant, transports included.
    Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps replaces a profile's transports
    by its own (shared memory and UDPv4 to localhost), so the nodes' environment
    (scripts/env.sh, RIG_DDS_PROFILE) gives them SYSTEM_DEFAULT, under which the profile
    decides where DDS goes: the rig's (ros2_ws/config/dds) keep it on this machine, shared
    memory only or UDPv4 bound to 127.0.0.1. A missing file, or one that is not a Fast DDS
    profiles file, is a ValueError naming it."""
    p = Path(path).resolve()
    if not p.is_file():
        raise ValueError(f'DDS profile not found: {path}')
    head = p.read_text(errors='replace')[:4096]
    if '<profiles' not in head and '<dds' not in head:
        raise ValueError(f'{path}: not a Fast DDS XML profiles file (no <profiles> element)')
    return {'RIG_DDS_PROFILE': str(p)}


def run_scenario(s, bag: Path, log_dir: Path, **kwargs) -> dict[str, int]:
    """:func:`run_graph` of a scenario (ev_rig.compose.scenario.Scenario, with its overlays),
    ``kwargs`` as for run_graph (exchange, faults, real_time, live, ...)."""
    return run_graph(s.route, s.mechanics, s.duration_s, bag, log_dir, s.plant_params_file,
                     s.controllers_file, controller_overlays=s.controller_overlays,
                     torque_controller=s.torque_controller,
                     speed_controller=s.speed_controller, recording=s.recording,
                     sample_windows_s=s.sample_windows_s, master_strategy=s.master_strategy,
                     name=s.name, description=s.description, **kwargs)


class GraphInterrupted(KeyboardInterrupt):
    """The launcher was interrupted (Ctrl-C, SIGTERM, SIGHUP); every node it started has been
    stopped. ``codes``: their exit codes."""

    def __init__(self, codes: dict[str, int]) -> None:
        super().__init__('interrupted')
        self.codes = codes


def _wait_for_plant(procs, plant_log, on_running, step_timeout_s, watchdog) -> None:
    """Until the plant exits, or another node dies and the plant does not stop on its own, or
    the plant makes no progress (``watchdog``: its Heartbeat and the stall timeout; then it is
    killed). The plant's progress lines (a long run logs one every 10 %) are echoed to
    stderr."""
    seen = 0
    heartbeat, stall_timeout_s = watchdog
    while procs['plant'].poll() is None:
        text = plant_log.read_text() if plant_log.is_file() else ''
        complete = text.rfind('\n') + 1          # whole lines only
        for line in text[seen:complete].splitlines():
            if 'progress:' in line:
                print(f'graph: plant {line.split("progress: ", 1)[1]}', file=sys.stderr)
        seen = max(seen, complete)
        limit = stall_timeout_s if 'starting:' in text else max(START_STALL_S, stall_timeout_s)
        age = heartbeat.age_s()
        if age > limit:
            print(f'graph: the plant made no progress for {age:.0f} s (no heartbeat in '
                  f'{heartbeat.path}: frozen or livelocked); killing it and stopping the run',
                  file=sys.stderr)
            procs['plant'].kill()
            procs['plant'].wait()
            break
        if on_running is not None and 'starting:' in text:
            on_running(procs)
            on_running = None
        dead = [n for n, p in procs.items() if n != 'plant' and p.poll() is not None]
        if 'recorder' in dead:
            # the plant does not wait for the recorder: what it steps now is not recorded
            _recorder_died(procs)
            break
        if dead and procs['plant'].poll() is None:
            # the plant notices a silent node itself (step timeout) and stops naming it:
            # wait a bounded time for it to stop on its own (generous: a loaded machine may
            # be slow), then stop it
            give_up = time.monotonic() + step_timeout_s + 5.0
            while procs['plant'].poll() is None and time.monotonic() < give_up:
                time.sleep(0.05)
            break
        time.sleep(0.1)
    else:
        # the plant stopped first, but the recorder may have died before (its publishers
        # stall on a dead reliable reader, and the plant's step timeout can beat this loop's
        # next look on a loaded machine): say so all the same
        if procs['recorder'].poll() not in (None, 0):
            _recorder_died(procs)


def _recorder_died(procs) -> None:
    print(f'graph: the recorder died (exit {_exit_status(procs["recorder"].returncode)})'
          '; stopping the run', file=sys.stderr)


#: The nodes a run starts, by log name (``<log_dir>/<name>.log``).
NODE_LOGS = ('plant', 'inverter_controller_left', 'inverter_controller_right', 'driver',
             'differential', 'recorder')
_STATS = re.compile(r'stats: cpu_s=([\d.]+) peak_rss_mb=([\d.]+) published=(\d+) taken=(\d+)')


def node_stats(log_dir: Path) -> dict[str, tuple[float, float, int, int]]:
    """Per node of a finished run: (CPU s, peak memory MB, messages published, messages taken),
    from the line each node prints as it exits (ev_common.ros.NodeStats)."""
    out = {}
    for name in NODE_LOGS:
        log = log_dir / f'{name}.log'
        found = _STATS.findall(log.read_text()) if log.is_file() else []
        if found:
            cpu, rss, pub, take = found[-1]
            out[name] = (float(cpu), float(rss), int(pub), int(take))
    return out


def stepping_time(codes: dict[str, int], log_dir: Path) -> tuple[int, float]:
    """(ticks, wall seconds) of the plant's stepping loop, from the line it logs at the end of
    a run (``done: N ticks in S s``); a failed run raises with the codes and the log's tail."""
    log = (log_dir / 'plant.log').read_text()
    m = re.search(r'done: (\d+) ticks in ([\d.]+) s', log)
    if codes.get('plant') != 0 or m is None:
        raise RuntimeError(f'graph run failed: exit codes {codes}\n{log[-2000:]}')
    return int(m.group(1)), float(m.group(2))


def _exit_status(code: int) -> str:
    """``3``, or ``-9 (SIGKILL)`` for a process a signal ended."""
    if code is not None and code < 0:
        with contextlib.suppress(ValueError):
            return f'{code} ({signal.Signals(-code).name})'
    return str(code)


def _status(name: str, returncode: int, log_dir: Path) -> int:
    """A node's exit status: its return code, or, where a signal ended it after it had logged
    its status (ev_common.node_process.EXIT_STATUS_MARK: its work was done, and the ROS teardown
    that follows crashed), that status, with a line saying so."""
    if returncode >= 0 or returncode == -signal.SIGINT:
        return returncode
    try:
        lines = (log_dir / f'{name}.log').read_text(errors='replace').splitlines()
    except OSError:
        return returncode
    marks = [x for x in lines[-4:] if x.startswith(EXIT_STATUS_MARK)]
    if not marks:
        return returncode
    status = int(marks[-1][len(EXIT_STATUS_MARK):])
    print(f'graph: {name} exited {status} and then died of {_exit_status(returncode)} while '
          'tearing ROS down (its work was done; the status is the one it gave)', file=sys.stderr)
    return status


def report_codes(codes: dict[str, int], log_dir: Path, bag: Path) -> None:
    """What went wrong, node by node, on stderr: a node stopped before the run's end says
    how far it got (one line); a failed one gets the tail of its log; a failed recorder also
    what is on disk of the recording and how to recover it."""
    for name, code in codes.items():
        if code in (0, -signal.SIGINT):
            continue
        lines = (log_dir / f'{name}.log').read_text(errors='replace').splitlines()
        if code == EXIT_STOPPED:
            why = [x for x in lines if "stopped before the run's end" in x]
            print(f'graph: {name} was stopped before the run\'s end'
                  f'{": " + why[-1].split("end: ", 1)[1] if why else ""}', file=sys.stderr)
            continue
        print(f'graph: {name} failed (exit {_exit_status(code)}); last lines of its log:',
              file=sys.stderr)
        print('\n'.join('  ' + x for x in lines[-8:]), file=sys.stderr)
    if codes.get('recorder') not in (0, None):
        print(f'graph: {_bag_state(bag)}', file=sys.stderr)


def _bag_state(bag: Path) -> str:
    """One line on what a run left on disk: the bag and whether its recording is complete."""
    from ev_common.bag import BagError, read_metadata, recording_problems
    partial = bag.with_name(bag.name + '.partial')
    if not bag.exists():
        return (f'the recording is partial: no bag was finished; {partial} holds what was '
                f'written (recover it: python -m ev_rig.analyze --salvage {partial})'
                if partial.exists() else 'the recording is lost: no bag was written')
    try:
        problems = recording_problems(read_metadata(bag))
    except BagError as exc:
        return f'{bag} is not readable: {exc}'
    return (f'{bag}: the recording is incomplete ({"; ".join(problems)})' if problems
            else f'{bag}: complete')


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='python -m ev_rig.graph', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    from ev_rig.cli import add
    add(ap, 'scenario', 'route', 'mechanics', 'duration', 'plant-params', 'plant-overlay',
        'controller-params', 'controller-overlay')
    ap.add_argument('--out', type=Path, default=ROOT / 'out' / 'graph.mcap')
    ap.add_argument('--exchange', choices=('tick', 'switching'), default='tick',
                    help='tick: the plant hosts the laws (default); switching: one exchange '
                         'per switching period, the controllers run the laws')
    add(ap, 'torque-controller', 'speed-controller', 'master-strategy')
    ap.add_argument('--record', choices=tuple(RECORDING),
                    help='recording profile of /plant/samples (as python -m ev_rig.run)')
    ap.add_argument('--sample-window', action='append', default=[], type=parse_window,
                    metavar='START:END', help='a window (s) of the windows profile; repeatable')
    ap.add_argument('--real-time', action='store_true',
                    help='pace the run so that simulated time follows the wall clock, and '
                         'count the ticks that start late (default: as fast as the lockstep '
                         'goes)')
    ap.add_argument('--rt-priority', type=int, default=10, metavar='N',
                    help='with --real-time: the SCHED_FIFO priority (1-99) of the plant and the '
                         'inverter controllers, the lockstep chain; 0: the normal class '
                         '(default 10)')
    ap.add_argument('--affinity', action='store_true',
                    help='with --real-time: the lockstep chain on the last CPU, the other nodes '
                         'on the rest (default: every node free on every CPU; on two CPUs the '
                         'chain on one falls below real time, docs/graph.md)')
    ap.add_argument('--lock-memory', action='store_true',
                    help='with --real-time: mlockall in every node (default: pageable memory)')
    ap.add_argument('--dds-profile', metavar='FILE',
                    help='a Fast DDS XML profiles file for every node (ros2_ws/config/dds: '
                         'shm_only.xml, udp_loopback.xml; docs/graph.md measures them; '
                         'default: rmw_fastrtps\'s localhost transports, shared memory and '
                         'UDPv4)')
    ap.add_argument('--record-direct', action='store_true',
                    help='the recorder subscribes to the loop\'s topics itself (default: the '
                         'plant relays their messages to it once per vehicle period, '
                         '/plant/exchange; docs/graph.md measures both)')
    add(ap, 'live', helps={'live': 'the recorder streams the run to Foxglove while it goes '
                                   '(ev_rig.graph.live; default 127.0.0.1:8765): with --real-time '
                                   'a '
                                   'live SIL view'})
    ap.add_argument('--no-analyze', action='store_true')
    args = ap.parse_args(argv)
    from ev_common.config import ConfigError
    from ev_rig.compose.scenario import Scenario, load_scenario, resolve
    log_dir = args.out.with_suffix('.logs')
    try:
        s = (load_scenario(args.scenario) if args.scenario else Scenario()).replace(
            route=args.route, mechanics=args.mechanics, duration_s=args.duration,
            plant_params_file=args.plant_params, controllers_file=args.controller_params,
            controller_overlays=args.controller_overlay,
            torque_controller=args.torque_controller, speed_controller=args.speed_controller,
            master_strategy=args.master_strategy, recording=args.record,
            sample_windows_s=tuple(args.sample_window) or None
        ).with_plant_overlay(args.plant_overlay)
        # every file and value checked here, with the runner's named errors, before any node
        # starts (the nodes would each report it, in their logs)
        r = resolve(s)
        require_hostable(r.controller.torque_controller, args.exchange)
        if r.plant.protection.on_trip == 'stop':
            raise ConfigError('protection.on_trip: stop ends a run on the composed runner '
                              '(python -m ev_rig.run); the graph runs its whole duration, so '
                              'give it on_trip: continue (the gates stay off after a trip)')
        measures = realtime.RealTimeMeasures(
            priority=args.rt_priority, affinity=args.affinity,
            lock_memory=args.lock_memory) if args.real_time else None
        if args.dds_profile:
            dds_profile_env(args.dds_profile)
        live = ''
        if args.live is not None:
            from ev_rig.graph.live import parse_live
            host, port = parse_live(args.live)
            live = f'{host}:{port}'
    except (ConfigError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    if live:
        print(f'graph: live view: open ws://{live} in Foxglove (layout '
              'docs/foxglove/ev_rig.json)', file=sys.stderr)
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        log_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f'error: cannot create the bag\'s folder {args.out.parent} or the logs\' '
              f'{log_dir}: {exc.strerror}', file=sys.stderr)
        return 2
    t0 = time.monotonic()

    def _signalled(signum, _frame) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)
    # SIGINT too: a launcher started with SIGINT ignored (by a parent that ignores it, as a
    # test runner's worker may) would otherwise inherit the ignore and run on to the end
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _signalled)
    try:
        codes = run_scenario(s, args.out, log_dir, exchange=args.exchange,
                             real_time=args.real_time, live=live, measures=measures,
                             dds_profile=args.dds_profile, relay=not args.record_direct)
    except GraphInterrupted as exc:
        print(f'graph: interrupted after {time.monotonic() - t0:.1f} s; every node it started '
              f'has stopped (exit codes {exc.codes}); logs in {log_dir}', file=sys.stderr)
        print(f'graph: {_bag_state(args.out)}', file=sys.stderr)
        return 130
    if args.real_time:
        paced = re.findall(r'paced at real time: .*', (log_dir / 'plant.log').read_text())
        if paced:
            print('graph: the plant ' + paced[-1])
        for node, got in real_time_report(log_dir).items():
            locked = f', {got["locked_kb"] / 1024:.0f} MB locked' if got['locked_kb'] else ''
            prio = f' {got["priority"]}' if got['priority'] else ''
            print(f'graph: {node}: {got["policy"]}{prio} on CPU '
                  f'{",".join(map(str, got["cpus"]))}{locked}')
        report = log_dir / PACING_REPORT
        if report.is_file():
            from ev_rig.analysis.plots import plot_lateness
            png = args.out.with_name(args.out.stem + '.lateness.png')
            plot_lateness(json.loads(report.read_text()), png)
            print(f'graph: lateness histogram: {png}')
    print(f'graph: finished in {time.monotonic() - t0:.1f} s; exit codes {codes}; logs in '
          f'{log_dir}')
    report_codes(codes, log_dir, args.out)
    if codes.get('plant') != 0 or codes.get('recorder') != 0:
        return 1
    if not args.no_analyze:
        from ev_rig.analysis.report import analyze_and_report
        analyze_and_report(args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())

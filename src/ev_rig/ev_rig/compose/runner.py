"""The composed runner: the rig's components in one process, in the schedule of the ROS graph.

Per control tick k (time t_k = k Tc, integer nanoseconds, no accumulated rounding), with m =
Tv / Tc ticks per vehicle period:

1. at the start of a vehicle period t_j (k a multiple of m): driver: /driver/command at t_j from
   the profile (held for the period's ticks); electronic differential:
   /differential/wheel_speed_reference at t_j, the wheel speed references and their rates over
   the period;
2. inverter controllers (left, right): speed loops on the wheel speeds the plant published at
   t_k against the reference at t_k (ev_common.speed_loop.reference_at), law parameters ->
   /inverter/<side>/command at t_k;
3. plant (tick mode, hosting both laws): advances [t_k, t_k+1) in one batched call and publishes
   /plant/wheels at t_k+1; at the end of a vehicle period also /clock and the period's
   /plant/state (one row per tick, with the laws' states) and /plant/samples.

Before the first tick the plant publishes its initial /clock, /plant/wheels and /plant/state at
t_0. Every message is CDR-encoded as the nodes publish it and written to an MCAP bag
(:mod:`ev_common.bag`); the analysis reads only that bag.

Command line: ``python -m ev_rig.run --help``.
"""
from __future__ import annotations

import contextlib
import dataclasses
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Callable

import yaml

from ev_common import messages
from ev_common.bag import BagWriter, TickFrame, ends_early, mark_recording
from ev_common.cdr import encode_clock
from ev_common.plugins import ControllerFault, require_hostable
from ev_common.speed_loop import reference_at
from ev_common.topics import (
    CLOCK_TOPIC,
    DIFFERENTIAL_TOPIC,
    DRIVER_CHANNELS,
    DRIVER_TOPIC,
    PLANT_STATE_TOPIC,
    SAMPLES_TOPIC,
    SIDE_WHEELS,
    SIDES,
    TOPICS,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
)
from ev_controllers.differential import wheel_speed_references
from ev_controllers.inverter_controller import (
    InverterController,
    command_names,
    law_names,
    make_law_by_name,
)
from ev_driver.driver import Driver
from ev_plant.host import PeriodRecord, PlantHost
from ev_plant.layout import OMEGA_W, SAMPLE_NAMES
from ev_plant.plant import PlantError
from ev_rig.compose.scenario import ResolvedScenario, sample_blocks
from ev_rig.compose.tick import (
    DONE,
    PLANT_NOT_FINITE,
    SPEED_ERROR,
    TICK_FRAME_SOURCES,
    CompiledTick,
    TickFrames,
)

_WHEEL_INDEX = {w: i for i, w in enumerate(WHEEL_NAMES)}
_I_SPEED, _I_RATE, _I_STEER = (DRIVER_CHANNELS.index(c) for c in (
    'speed_reference_m_per_s', 'speed_reference_rate_m_per_s2', 'steering_angle_rad'))


def _vehicle_period(driver: Driver, r: ResolvedScenario, t_ns: int, write, enc_driver,
                    enc_ref) -> tuple[list[float], dict[str, tuple[float, float]]]:
    """The vehicle-rate nodes at the start of a vehicle period t_j: the driver's command and
    the differential's references, written as they publish them; returns the command and
    each side's (reference at t_j, rate over the period)."""
    cmd = driver.command(t_ns * 1e-9)
    w_left, w_right = wheel_speed_references(cmd[_I_SPEED], cmd[_I_STEER], r.differential)
    a_left, a_right = wheel_speed_references(cmd[_I_RATE], cmd[_I_STEER], r.differential)
    write(DRIVER_TOPIC, t_ns, enc_driver.encode(t_ns, cmd))
    write(DIFFERENTIAL_TOPIC, t_ns, enc_ref.encode(t_ns, (w_left, w_right, w_left, w_right),
                                                   (a_left, a_right, a_left, a_right)))
    return cmd, {'left': (w_left, a_left), 'right': (w_right, a_right)}


@dataclasses.dataclass(frozen=True)
class RunResult:
    bag_path: Path
    ticks: int
    sim_time_s: float
    wall_time_s: float       # the tick loop with recording, not the compilation before it
    interrupted: bool
    compile_s: float = 0.0
    #: the inverters' trips (ev_plant.protection.TripEvent), in time order
    trips: tuple = ()
    #: True when a trip ended the run (protection.on_trip: stop): a result, not an interruption
    stopped_by_trip: bool = False

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float('inf')


class Progress:
    """Simulated time, real-time factor and ETA on stderr: one updating line on a terminal,
    a line per 10 % otherwise (logs stay readable)."""

    def __init__(self, total_s: float, enabled: bool = True, stream=sys.stderr) -> None:
        self.total_s = total_s
        self.enabled = enabled
        self.stream = stream
        self.tty = enabled and stream.isatty()
        self.t0 = time.perf_counter()
        self._next_wall = 0.0
        self._next_frac = 0.1

    def update(self, sim_s: float, force: bool = False) -> None:
        if not self.enabled:
            return
        wall = time.perf_counter() - self.t0
        frac = sim_s / self.total_s
        if self.tty:
            if wall < self._next_wall and not force:
                return
            self._next_wall = wall + 0.25
        elif frac + 1e-12 < self._next_frac and not force:
            return
        else:
            self._next_frac = (int(frac * 10 + 1e-9) + 1) / 10
        rtf = sim_s / wall if wall > 0 else 0.0
        eta = (self.total_s - sim_s) / rtf if rtf > 0 else float('nan')
        line = (f'sim {sim_s:7.3f} / {self.total_s:.3f} s  {100 * frac:5.1f} %  '
                f'{rtf:6.1f}x real time  ETA {eta:6.1f} s')
        self.stream.write(('\r' + line) if self.tty else line + '\n')
        self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


def _python_commands(fast: CompiledTick, controllers: dict[str, InverterController],
                     law_name: str, refs: dict[str, tuple[float, float]], tick: int,
                     tc_ns: int) -> None:
    """Tick ``tick`` of the vehicle period of controllers that run in Python: each side's
    command from the wheel speeds at the tick's start, given to the host as the plant node
    takes it (its checks raise the node's errors)."""
    host = fast.host
    x = host.plant.state
    for side in SIDES:
        i_f, i_r = (_WHEEL_INDEX[w] for w in SIDE_WHEELS[side])
        ref, rate = refs[side]
        command = controllers[side].tick(reference_at(ref, rate, tick * tc_ns),
                                         x[OMEGA_W + i_f], x[OMEGA_W + i_r])
        host.set_law_command(side, law_name, command)
        fast.set_command(side, tick, command)


def _periods(fast: CompiledTick, r: ResolvedScenario, driver: Driver,
             controllers: dict[str, InverterController], write, frame: TickFrame,
             encoders: tuple, keep_samples: list[bool], prog: Progress, stop_asked: list[int],
             on_tick: Callable[[int], None] | None) -> int:
    """The run's ticks through the compiled tick (ev_rig.compose.tick): per vehicle period the
    driver's and the differential's messages, then the period's ticks in one call, or one
    call per tick where each tick is held (``on_tick``), watched (a live view sees each tick
    as it is written) or has a controller in Python; each call's tick frames are written as
    one block. Returns the ticks done: a stop request ends the run after the call under way
    (a whole vehicle period, or a tick), so the bag holds whole ticks and whole periods."""
    enc_driver, enc_ref, enc_state, enc_samples = encoders
    sim = r.plant.sim
    tc_ns = int(round(sim.tc_s * 1e9))
    m = sim.ticks_per_vehicle_period
    n_samples = m * sim.periods_per_tick
    per_tick = frame.tapped or on_tick is not None or fast.external
    law_name = r.controller.torque_controller
    frames = TickFrames(frame.block, TICK_FRAME_SOURCES, m)
    out = fast.out
    calls = [(i, 1) for i in range(m)] if per_tick else [(0, m)]
    k = 0
    for j in range(r.n_ticks // m):
        t_0 = k * tc_ns
        cmd, refs = _vehicle_period(driver, r, t_0, write, enc_driver, enc_ref)
        fast.start_period(cmd, refs['left'], refs['right'], t_0, tc_ns)
        for first, n in calls:
            if fast.external:
                _python_commands(fast, controllers, law_name, refs, first, tc_ns)
            status, done = fast.advance(first, n)
            if done:
                rows = slice(first, first + done)
                data, times = frames.fill(k, tc_ns, out.commands_left[rows],
                                          out.commands_right[rows], out.wheels[rows], done)
                frame.write_block(data, times)
            k += done
            if first + done == m:     # the vehicle period ends: clock, states and samples
                t_b = k * tc_ns
                write(CLOCK_TOPIC, t_b, encode_clock(t_b))
                write(PLANT_STATE_TOPIC, t_b, enc_state.encode(out.states[:m]))
                if keep_samples[j]:
                    write(SAMPLES_TOPIC, t_b, enc_samples.encode(out.samples[:n_samples]))
            prog.update(k * tc_ns * 1e-9)
            if status != DONE:
                _raise_stop(fast, controllers, status, refs, (first + done) * tc_ns)
            if first + done == m and fast.host.plant.stopped_by_trip:
                return k
            if on_tick is not None:
                try:
                    on_tick(k - 1)
                except KeyboardInterrupt:
                    stop_asked.append(signal.SIGINT)
            if stop_asked:
                return k
    return k


def _raise_stop(fast: CompiledTick, controllers: dict[str, InverterController], status: int,
                refs: dict[str, tuple[float, float]], elapsed_ns: int) -> None:
    """The error of the tick the compiled call stopped before (``elapsed_ns`` after the start
    of its vehicle period, whose references are ``refs``), as the components name it."""
    plant = fast.host.plant
    if status == PLANT_NOT_FINITE:
        plant.period_index += plant.params.sim.periods_per_tick   # the tick it integrated
        raise plant.non_finite_error()
    side = fast.stopped_side()
    if status == SPEED_ERROR:       # the speed loop's step names it
        x = plant.state
        for s, (ref, rate) in refs.items():
            i_f, i_r = (_WHEEL_INDEX[w] for w in SIDE_WHEELS[s])
            controllers[s].speed_loop.step(reference_at(ref, rate, elapsed_ns),
                                           0.5 * (x[OMEGA_W + i_f] + x[OMEGA_W + i_r]))
    law = controllers[side].p.torque_controller
    raise PlantError(f'inverter {side}: command for law {law!r} has non-finite parameters at '
                     f'[0, 1] (from the {controllers[side].p.speed_controller} speed loop); '
                     'not integrated')


@contextlib.contextmanager
def _stop_between_ticks():
    """While the tick loop runs, SIGINT and SIGTERM only ask it to stop (the yielded list gets
    the signal): it stops after a whole tick, so the bag never holds half of one (a tick's
    wheels without its vehicle period's state). Only the main thread can take signals; run from
    another thread the loop has no stop request and Ctrl-C is the caller's."""
    asked: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield asked
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def ask(signum, _frame) -> None:
        asked.append(signum)
    for sig in previous:
        signal.signal(sig, ask)
    try:
        yield asked
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


#: What stops a run mid-way (a diverging plant, a controller's fault, a loop's non-finite
#: speed error): the bag is then closed marked incomplete, and the error re-raised.
MID_RUN_FAULTS = (PlantError, ControllerFault, ValueError)


def run(r: ResolvedScenario, bag_path: str | Path, progress: bool = True,
        compression: str = 'zstd', on_tick: Callable[[int], None] | None = None,
        live=None, scratch: bool = False) -> RunResult:
    """Run scenario ``r`` and record it to ``bag_path``. Ctrl-C or SIGTERM ends the run early,
    after the vehicle period under way (the tick under way where ticks are held, watched by a
    live view or have a controller in Python), with a complete, readable bag
    (``RunResult.interrupted``); any other error closes the bag too and is re-raised.
    ``on_tick(k)`` is called after each tick (a KeyboardInterrupt it raises stops the run as a
    signal does). ``live``: an ev_rig.graph.live.LiveView that streams what is recorded while the
    run goes.

    A tick's three messages are encoded together by one :class:`ev_common.bag.TickFrame`; the
    bytes are those of encoding each message on its own (as a node publishes it).
    ``scratch``: the bag is only read back once, by chunk, then deleted (a sweep's run that
    keeps no bag): written without CRCs and message indexes (ev_common.bag.BagWriter).
    A switching-only law (an FMU's) is a ConfigError: the runner hosts its laws.
    """
    require_hostable(r.controller.torque_controller, 'tick')
    sim = r.plant.sim
    host = PlantHost(r.plant, lambda name: make_law_by_name(name, r.controller, sim.ts_s))
    driver = Driver(r.profile, sim.tv_s)
    controllers = {s: InverterController(r.controller, s, sim.tc_s, sim.ts_s) for s in SIDES}
    law_name = r.controller.torque_controller
    state_names = law_names(law_name)[1]

    enc_wheels = messages.wheels_encoder()
    enc_state = messages.plant_state_encoder(state_names, state_names)
    enc_driver, enc_ref = messages.driver_encoder(), messages.reference_encoder()
    enc_samples = messages.samples_encoder(SAMPLE_NAMES)
    lay_cmd = messages.command_encoder(law_name, command_names(law_name)).layout
    tick_messages = [
        (command_topic('left'), lay_cmd, 0), (command_topic('right'), lay_cmd, 0),
        (WHEELS_TOPIC, enc_wheels.layout, 1)]
    m = sim.ticks_per_vehicle_period

    t_compile = time.perf_counter()
    host.prepare(law_name, driver.command(0.0), compile=False)
    fast = CompiledTick(host, controllers, m)
    fast.compile(driver.command(0.0))
    compile_s = time.perf_counter() - t_compile
    n_ticks = r.n_ticks
    prog = Progress(n_ticks * sim.tc_s, progress)
    metadata = r.metadata()     # the run's description (YAML): set-up, as the compilation
    t_start = time.perf_counter()
    k = 0
    interrupted = False
    with BagWriter(bag_path, TOPICS, metadata, compression=compression,
                   scratch=scratch) as bag, \
            _stop_between_ticks() as stop_asked:
        bag.tap = live
        frame = bag.frame(tick_messages)
        write = bag.write
        try:
            # the plant's publication of its initial state, at t_0
            speeds, torques = host.wheel_outputs()
            write(WHEELS_TOPIC, 0, enc_wheels.encode(0, (), speeds.tolist(), torques.tolist()))
            initial = PeriodRecord(1, sim.periods_per_tick, len(SAMPLE_NAMES))
            initial.add_state(0, host.state_channels())
            write(PLANT_STATE_TOPIC, 0, enc_state.encode(initial.take_states()))
            write(CLOCK_TOPIC, 0, encode_clock(0))
            k = _periods(fast, r, driver, controllers, write, frame,
                         (enc_driver, enc_ref, enc_state, enc_samples),
                         sample_blocks(r).tolist(), prog, stop_asked, on_tick)
        except KeyboardInterrupt:   # before the first tick, or where no handler could be set
            interrupted = True
        except MID_RUN_FAULTS as exc:
            # a fault mid-run (the plant, a controller, a loop's non-finite error): the bag
            # keeps what was recorded and says where it ends, as the graph's recorder does
            mark_recording(bag, [ends_early(host.plant.time_s, n_ticks * sim.tc_s,
                                            f'fault: {exc}')])
            raise
        stopped = host.plant.stopped_by_trip
        interrupted = interrupted or (k < n_ticks and not stopped)
        # as the graph's recorder writes them: the composed runner is never paced, and its
        # recording is incomplete only when the run was interrupted (a trip that stops the
        # run ends a complete recording of a shorter run)
        bag.add_metadata('rig.pacing', {'yaml': yaml.safe_dump(
            {'real_time': False, 'overruns': 0, 'ticks': k})})
        # the trips are in the recorded /plant/state (its trip_* channels), as the graph's
        # recorder has them: the bag's metadata stays the graph's
        trips = host.plant.trips()
        mark_recording(bag, [ends_early(k * sim.tc_s, n_ticks * sim.tc_s,
                                        'the run was interrupted')] if interrupted else [])
    prog.done()
    return RunResult(Path(bag_path), k, k * sim.tc_s, time.perf_counter() - t_start, interrupted,
                     compile_s, trips, stopped)

"""The composed tick: both inverter controllers and the plant, tick after tick, in one
compiled call (a vehicle period's ticks, or one tick where the runner holds each).

Per control tick k (the schedule of ev_rig.compose.runner, which the ROS graph runs too):

1. each side's controller (ev_controllers.inverter_controller.controller_tick): its speed loop
   on the mean of its front and rear wheel speeds (the plant's state at t_k) against the side's
   reference at t_k (ev_common.speed_loop.reference_at: the vehicle period's reference and
   rate), the split of the loop's output into the motors' torque reference and the friction
   brakes' torque (ev_controllers.inverter_controller.split_brake), and the flux strategy's
   reference, written into the law's parameters, which the plant's hosted law takes as its
   command; the brake torque min(B, B_max) on the side's two wheels. A controller whose speed
   loop has no compiled form (a plug-in's ``step`` alone) runs in Python before the call
   (:meth:`CompiledTick.set_command`), and the call takes its command as given;
2. the plant kernel's tick (ev_plant.kernel.advance_tick, the same function the plant node
   calls), then the outputs the topics carry: commands, wheel speeds and motor torques, and
   the /plant/state row (ev_plant.host.state_row, as the plant node's).

The call stops at the first tick it cannot finish (a non-finite speed error, a non-finite
command, a non-finite plant state) and says which; the runner then raises the error the
components name there (ev_rig.compose.runner._raise_stop: the speed loop's own ``step`` names a
non-finite speed error, the plant its non-finite state). The ROS graph, which runs the same
components as separate nodes, is the independent implementation it is tested against, message
for message (tests/ev_rig/test_graph.py).
"""
from __future__ import annotations

import struct
from typing import NamedTuple

import numba
import numpy as np

from ev_common.jit import jit_law_host, jit_nrt
from ev_common.speed_loop import CompiledSpeedLoop, py_min, reference_at
from ev_common.topics import SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_controllers.dtc import P_T_REF
from ev_controllers.inverter_controller import (
    N_CONSTS,
    InverterController,
    controller_tick,
)
from ev_controllers.speed import N_PI, pi_step
from ev_plant import kernel
from ev_plant.host import N_STATE_CHANNELS, PlantHost, state_row
from ev_plant.layout import N_SAMPLE, OMEGA_W, RD_BRAKE, SM_VDC

#: How the call ended (``ints[CI_STATUS]``): every tick done, or the tick it stopped before.
DONE, SPEED_ERROR, BAD_COMMAND, PLANT_NOT_FINITE = 0, 1, 2, 3
#: The call's integers: the plant's period index at the call, the first tick's index in its
#: vehicle period, the ticks asked, the vehicle period's start and the tick (ns), whether the
#: commands are given (1: a controller runs in Python); then what the call reports: its status,
#: the ticks done, the side it stopped at.
(CI_PERIOD, CI_FIRST, CI_N, CI_T0, CI_TC, CI_EXTERNAL, CI_STATUS, CI_DONE, CI_SIDE) = range(9)
N_CALL_INTS = 9
#: The call's floats: each side's wheel speed reference at the vehicle period's start and its
#: rate (rad/s, rad/s^2), the bus of the last tick's last period (V; in and out), the pacing
#: overruns of the state rows.
CF_REF_L, CF_REF_R, CF_RATE_L, CF_RATE_R, CF_LAST_VDC, CF_OVERRUNS = range(6)
N_CALL_FLOATS = 6


class TickOutputs(NamedTuple):
    """What a call writes, row i for the i-th tick of the vehicle period: the periods'
    samples (N_SAMPLE columns), each side's command (law parameters, then the front and rear
    brake torque), the wheels (4 speeds rad/s, 4 motor torques N m), the /plant/state rows
    (t_s, the PLANT_STATE_CHANNELS, the left and the right law's state), and the present
    state's kernel outputs (ev_plant.kernel.tick_outputs)."""

    samples: np.ndarray
    commands_left: np.ndarray
    commands_right: np.ndarray
    wheels: np.ndarray
    states: np.ndarray
    tick_out: np.ndarray


@jit_law_host
def advance_ticks(plant, sim, law_l, hosted_l, law_r, hosted_r, loop_l, ctl_l, loop_r, ctl_r,
                  wheels_of_side, ints, floats, out):
    """The ticks ``ints[CI_FIRST]`` .. + ``ints[CI_N]`` - 1 of a vehicle period (module
    docstring), in place on the plant's arrays (``plant``: ev_plant.plant.KernelArrays) and the
    controllers' and laws' states. ``sim``: (vehicle mode, substeps per period, Ts, periods per
    tick, B_max); ``hosted_*``: the hosted law's (state, params, table); ``ctl_*``: a
    controller's arrays (ev_controllers.inverter_controller.CompiledController: the loop's
    state, params and table, the flux state and params, the constants, the law parameters);
    ``wheels_of_side``: the wheel index of the left front, left rear, right front, right rear.
    ``ints``, ``floats``: the call's values (CI_*, CF_*); ``out``: :class:`TickOutputs`."""
    x, sw, mp, vp, soc_bp, ocv_v, road, brakes = plant
    vehicle_mode, n_sub, ts, periods_per_tick, brake_max = sim
    period0 = ints[CI_PERIOD]
    first = ints[CI_FIRST]
    tc_ns = ints[CI_TC]
    n_p = ctl_l[6].size
    n_sl = hosted_l[0].size
    last_vdc = floats[CF_LAST_VDC]
    for k in range(ints[CI_N]):
        i = first + k
        if ints[CI_EXTERNAL] == 0:
            # 1. the controllers, on the wheel speeds of the state at the tick's start
            ref_l = reference_at(floats[CF_REF_L], floats[CF_RATE_L], i * tc_ns)
            ref_r = reference_at(floats[CF_REF_R], floats[CF_RATE_R], i * tc_ns)
            omega_l = 0.5 * (x[OMEGA_W + wheels_of_side[0]] + x[OMEGA_W + wheels_of_side[1]])
            omega_r = 0.5 * (x[OMEGA_W + wheels_of_side[2]] + x[OMEGA_W + wheels_of_side[3]])
            for side in range(2):
                e = ref_l - omega_l if side == 0 else ref_r - omega_r
                if not np.isfinite(e):
                    ints[CI_STATUS] = SPEED_ERROR
                    ints[CI_DONE] = k
                    ints[CI_SIDE] = side
                    floats[CF_LAST_VDC] = last_vdc
                    return
            for side in range(2):
                i_f = wheels_of_side[2 * side]
                i_r = wheels_of_side[2 * side + 1]
                if side == 0:
                    brake = controller_tick(loop_l, ctl_l[0], ctl_l[1], ctl_l[2], ctl_l[3],
                                            ctl_l[4], ctl_l[5], ctl_l[6], ref_l, omega_l)
                    command, hosted, commands = ctl_l[6], hosted_l[1], out.commands_left
                else:
                    brake = controller_tick(loop_r, ctl_r[0], ctl_r[1], ctl_r[2], ctl_r[3],
                                            ctl_r[4], ctl_r[5], ctl_r[6], ref_r, omega_r)
                    command, hosted, commands = ctl_r[6], hosted_r[1], out.commands_right
                if not (np.isfinite(command[P_T_REF]) and np.isfinite(brake)):
                    ints[CI_STATUS] = BAD_COMMAND
                    ints[CI_DONE] = k
                    ints[CI_SIDE] = side
                    floats[CF_LAST_VDC] = last_vdc
                    return
                for c in range(n_p):
                    hosted[c] = command[c]
                    commands[i, c] = command[c]
                commands[i, n_p] = brake
                commands[i, n_p + 1] = brake
                b = py_min(brake, brake_max) if brake != 0.0 else 0.0
                brakes[i_f] = b
                brakes[i_r] = b
        for w in range(4):
            road[RD_BRAKE + w] = brakes[w]
        # 2. the plant's tick
        rows = out.samples[i * periods_per_tick:(i + 1) * periods_per_tick]
        finite = kernel.advance_tick(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode,
                                     period0 + k * periods_per_tick, periods_per_tick, n_sub,
                                     ts, periods_per_tick, law_l, hosted_l[0], hosted_l[1],
                                     hosted_l[2], law_r, hosted_r[0], hosted_r[1], hosted_r[2],
                                     rows)
        if not finite:
            ints[CI_STATUS] = PLANT_NOT_FINITE
            ints[CI_DONE] = k
            floats[CF_LAST_VDC] = last_vdc
            return
        last_vdc = rows[periods_per_tick - 1, SM_VDC]
        tick_out = out.tick_out
        kernel.tick_outputs(x, mp, vp, vehicle_mode, tick_out)
        for w in range(4):
            out.wheels[i, w] = x[OMEGA_W + w]
            out.wheels[i, 4 + w] = tick_out[kernel.TO_TORQUE + w]
        row = out.states[i]
        # t_s, as PeriodRecord.add_state writes it: the tick's end t_ns * 1e-9 (an integer
        # below 2^53 converts exactly, so the product is Python's)
        row[0] = (ints[CI_T0] + tc_ns * (i + 1)) * 1e-9
        state_row(x, last_vdc, tick_out, floats[CF_OVERRUNS], row[1:1 + N_STATE_CHANNELS])
        base = 1 + N_STATE_CHANNELS
        for c in range(n_sl):
            row[base + c] = hosted_l[0][c]
        for c in range(hosted_r[0].size):
            row[base + n_sl + c] = hosted_r[0][c]
    ints[CI_STATUS] = DONE
    ints[CI_DONE] = ints[CI_N]
    floats[CF_LAST_VDC] = last_vdc


#: Where a value of the runner's tick frame comes from (:class:`TickFrames`): per tick k,
#: the sequence numbers k + 1 (the commands, stamped t_k) and k + 2 (the wheels, t_k+1), the
#: stamps' times in ns and their (sec, nanosec), a column of the left or right command or of the
#: wheel outputs.
(SRC_SEQ_A, SRC_SEQ_B, SRC_T_A, SRC_T_B, SRC_STAMP_A, SRC_STAMP_B, SRC_CMD_L, SRC_CMD_R,
 SRC_WHEELS) = range(9)
#: The runner's tick frame, group by group (ev_rig.compose.runner: the left command, the right
#: command, the wheels; each message's sequence number, (log, publish) time, stamp, values).
TICK_FRAME_SOURCES = ((SRC_SEQ_A, 0), (SRC_T_A, 0), (SRC_STAMP_A, 0), (SRC_CMD_L, 0),
                      (SRC_SEQ_A, 0), (SRC_T_A, 0), (SRC_STAMP_A, 0), (SRC_CMD_R, 0),
                      (SRC_SEQ_B, 0), (SRC_T_B, 0), (SRC_STAMP_B, 0), (SRC_WHEELS, 0),
                      (SRC_WHEELS, 4))
_NS_PER_S = 1_000_000_000


@jit_nrt
def fill_tick_frames(raw, times, template, table, k0, tc_ns, cmd_l, cmd_r, wheels, n):
    """The bytes of ``n`` tick frames from tick ``k0`` into ``raw`` (``template`` per frame,
    then each value of ``table``'s rows (offset, bytes, source, column) little-endian at its
    offset; a float64 as its IEEE bits), and their (t_k, t_k+1) log times into ``times``."""
    size = template.size
    bits = np.empty(1, np.float64)
    as_int = bits.view(np.int64)
    for i in range(n):
        b = i * size
        raw[b:b + size] = template
        t_a = (k0 + i) * tc_ns
        t_b = t_a + tc_ns
        times[i, 0] = t_a
        times[i, 1] = t_b
        for r in range(table.shape[0]):
            src = table[r, 2]
            col = table[r, 3]
            if src == SRC_CMD_L:
                bits[0] = cmd_l[i, col]
                v = as_int[0]
            elif src == SRC_CMD_R:
                bits[0] = cmd_r[i, col]
                v = as_int[0]
            elif src == SRC_WHEELS:
                bits[0] = wheels[i, col]
                v = as_int[0]
            elif src == SRC_SEQ_A:
                v = k0 + i + 1
            elif src == SRC_SEQ_B:
                v = k0 + i + 2
            elif src == SRC_T_A:
                v = t_a
            elif src == SRC_T_B:
                v = t_b
            elif src == SRC_STAMP_A:
                v = t_a // _NS_PER_S if col == 0 else t_a % _NS_PER_S
            else:
                v = t_b // _NS_PER_S if col == 0 else t_b % _NS_PER_S
            at = b + table[r, 0]
            for j in range(table[r, 1]):
                raw[at + j] = (v >> (8 * j)) & 255


class TickFrames:
    """The runner's tick frames of a vehicle period, written by compiled code: the bytes that
    ``packer.pack`` gives for the same values (tests/ev_rig/test_tick.py: the bags are those
    of the tick-by-tick loop), without a Python call per tick. ``sources``: per group of
    ``packer`` (ev_common.cdr.BlockPacker) its (source, first column), as
    :data:`TICK_FRAME_SOURCES`."""

    def __init__(self, packer, sources, ticks_per_call: int) -> None:
        rows = []
        for pieces, (src, first) in zip(packer.pieces, sources, strict=True):
            value = 0
            for offset, code, count in pieces:
                width = struct.calcsize('<' + code)
                for i in range(count):
                    column = first + value if src in (SRC_CMD_L, SRC_CMD_R, SRC_WHEELS) else \
                        value if src in (SRC_STAMP_A, SRC_STAMP_B) else 0
                    rows.append((offset + i * width, width, src, column))
                    value += 1
        self.size = packer.size
        self._table = np.array(rows, dtype=np.int64)
        self._template = np.ascontiguousarray(packer.template)
        self._raw = np.empty(ticks_per_call * self.size, dtype=np.uint8)
        self._times = np.empty((ticks_per_call, 2), dtype=np.int64)
        self._entry = None

    def fill(self, k0: int, tc_ns: int, cmd_l: np.ndarray, cmd_r: np.ndarray,
             wheels: np.ndarray, n: int) -> tuple[bytes, np.ndarray]:
        """The frames of ticks k0 .. k0 + n - 1 and their log times (a view: use it before
        the next call)."""
        args = (self._raw, self._times, self._template, self._table, k0, tc_ns, cmd_l, cmd_r,
                wheels, n)
        if self._entry is None:     # the dispatcher's typing costs more than the call
            sig = tuple(numba.typeof(a) for a in args)
            fill_tick_frames.compile(sig)
            self._entry = fill_tick_frames.overloads[sig].entry_point
        self._entry(*args)
        return self._raw[:n * self.size].tobytes(), self._times[:n]


def unsupported(controllers: dict[str, InverterController]) -> str | None:
    """Why these controllers run in Python before each compiled tick (None: they run inside
    it): a speed loop without a compiled form."""
    for side, c in controllers.items():
        if c.compiled() is None:
            return (f'the {c.p.speed_controller} speed controller of the {side} inverter has no '
                    'compiled form')
    return None


#: A compiled controller's arrays where a side's controller runs in Python (never called).
def _placeholder(params: np.ndarray) -> tuple:
    loop = CompiledSpeedLoop(pi_step, np.zeros(1), np.zeros(N_PI), np.zeros(0))
    return loop, (loop.state, loop.params, loop.table, np.zeros(0), np.zeros(0),
                  np.zeros(N_CONSTS), params)


class CompiledTick:
    """:func:`advance_ticks` for one run: the plant host's arrays, the controllers' (fresh, as
    the runner builds them), and outputs for ``ticks_per_call`` ticks (a vehicle period).
    ``external``: a controller has no compiled form; each tick's commands then come from
    Python (:meth:`set_command`) and a call advances one tick."""

    def __init__(self, host: PlantHost, controllers: dict[str, InverterController],
                 ticks_per_call: int) -> None:
        self.host = host
        self.controllers = controllers
        plant = host.plant
        sim = plant.params.sim
        laws = [host.laws[s] for s in SIDES]
        if any(law is None for law in laws):
            raise ValueError('the compiled tick needs the host\'s laws (PlantHost.prepare)')
        for side, law in zip(SIDES, laws):
            law.check_table(controllers[side].law.params)     # once: the table never changes
        self.external = unsupported(controllers) is not None
        self._controllers = {}
        for side in SIDES:
            c = controllers[side].compiled()
            if c is None or self.external:
                self._controllers[side] = _placeholder(controllers[side].law.params)
            else:
                self._controllers[side] = (c.loop, (c.loop.state, c.loop.params, c.loop.table,
                                                    c.flux_state, c.flux_params, c.consts,
                                                    c.params))
        n_p = laws[0].params.size
        self.n_ticks = ticks_per_call
        n_state = 1 + N_STATE_CHANNELS + laws[0].state.size + laws[1].state.size
        self.out = TickOutputs(
            np.zeros((ticks_per_call * sim.periods_per_tick, N_SAMPLE)),
            np.zeros((ticks_per_call, n_p + 2)), np.zeros((ticks_per_call, n_p + 2)),
            np.zeros((ticks_per_call, 8)), np.zeros((ticks_per_call, n_state)), host.tick_out)
        self.commands = {'left': self.out.commands_left, 'right': self.out.commands_right}
        self.ints = np.zeros(N_CALL_INTS, dtype=np.int64)
        self.floats = np.zeros(N_CALL_FLOATS)
        self.ints[CI_EXTERNAL] = int(self.external)
        index = {w: i for i, w in enumerate(WHEEL_NAMES)}
        self._wheels_of_side = np.array([index[w] for s in SIDES for w in SIDE_WHEELS[s]],
                                        dtype=np.int64)
        self._sim = (plant.vehicle_mode, sim.substeps_per_period, sim.ts_s,
                     sim.periods_per_tick, plant.params.vehicle.brake_torque_max_n_m)
        self._args = None
        self._entry = None

    def compile(self, driver: list[float]) -> None:
        """Compile :func:`advance_ticks` for this run's laws and loops now (no tick is run),
        so that the first vehicle period runs at full speed."""
        self.start_period(driver, (0.0, 0.0), (0.0, 0.0), 0, 0)
        self.advance(0, 0)

    def start_period(self, driver: list[float], ref_left: tuple[float, float],
                     ref_right: tuple[float, float], t0_ns: int, tc_ns: int) -> None:
        """A vehicle period starts at ``t0_ns``: the road of ``driver`` and the sides' (wheel
        speed reference, rate) of the period."""
        host, plant = self.host, self.host.plant
        arrays = plant.arrays(host.road(driver))
        if self._args is None:
            (loop_l, ctl_l), (loop_r, ctl_r) = self._controllers['left'], \
                self._controllers['right']
            left, right = host.laws['left'], host.laws['right']
            self._args = (arrays, self._sim, left.fn, (left.state, left.params, left.table),
                          right.fn, (right.state, right.params, right.table), loop_l.fn, ctl_l,
                          loop_r.fn, ctl_r, self._wheels_of_side, self.ints, self.floats,
                          self.out)
        self.ints[CI_T0] = t0_ns
        self.ints[CI_TC] = tc_ns
        self.floats[CF_REF_L], self.floats[CF_RATE_L] = ref_left
        self.floats[CF_REF_R], self.floats[CF_RATE_R] = ref_right

    def set_command(self, side: str, tick: int, command: list[float]) -> None:
        """The command a controller running in Python gave for tick ``tick`` of the period,
        already set on the host (PlantHost.set_law_command), for the recorded outputs."""
        self.commands[side][tick, :] = command

    def advance(self, first: int, n_ticks: int) -> tuple[int, int]:
        """Ticks ``first`` .. ``first + n_ticks - 1`` of the present vehicle period (at most
        ``ticks_per_call`` in all; one at a time where :attr:`external`); returns (status,
        ticks done): the outputs' rows ``first`` .. hold those ticks."""
        if self.external and n_ticks > 1:
            raise ValueError('with a controller in Python the compiled tick advances one tick '
                             'per call')
        if first + n_ticks > self.n_ticks:
            raise ValueError(f'ticks {first}..{first + n_ticks - 1} are beyond the '
                             f'{self.n_ticks} ticks of a call')
        host, plant = self.host, self.host.plant
        ints, floats = self.ints, self.floats
        ints[CI_PERIOD] = plant.period_index
        ints[CI_FIRST] = first
        ints[CI_N] = n_ticks
        floats[CF_LAST_VDC] = host.last_vdc_v
        floats[CF_OVERRUNS] = float(host.pacing_overruns)
        if self._entry is None:
            # the dispatcher's typing of the argument tuples costs more than a tick: once
            sig = tuple(numba.typeof(a) for a in self._args)
            advance_ticks.compile(sig)
            self._entry = advance_ticks.overloads[sig].entry_point
        self._entry(*self._args)
        host.last_vdc_v = float(floats[CF_LAST_VDC])
        done = int(ints[CI_DONE])
        plant.period_index += done * plant.params.sim.periods_per_tick
        return int(ints[CI_STATUS]), done

    def stopped_side(self) -> str:
        """The side the last call stopped at (SPEED_ERROR, BAD_COMMAND)."""
        return SIDES[int(self.ints[CI_SIDE])]

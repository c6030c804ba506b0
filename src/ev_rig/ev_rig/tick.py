"""The composed runner's compiled tick: both inverter controllers and the plant, tick after
tick, in one compiled call per vehicle period.

Per control tick k of the call (the schedule of ev_rig.runner, which the ROS graph runs too):

1. each side's speed loop on the mean of its front and rear wheel speeds (the plant's state at
   t_k) against the side's reference at t_k (ev_common.speed_loop.reference_at: the vehicle
   period's reference and rate), through its compiled form (ev_common.speed_loop), then the
   split of its output into
   the motors' torque reference and the friction brakes' torque,

       T* = u, B = 0                            if u >= -T_max
       T* = -T_max, B = G (-T_max - u)          otherwise,

   written into the law's parameters (both motors' torque references), which the plant's
   hosted law takes as its command (ev_plant.host.PlantHost.set_law_command), and the brake
   torque min(B, B_max) on the side's two wheels;
2. the plant kernel's tick (ev_plant.kernel.advance_tick, the same function the plant node
   calls), then the outputs the topics carry: commands, wheel speeds and motor torques, and
   the /plant/state row (ev_plant.host.PlantHost.state_channels).

Every value is the one the Python path computes (ev_controllers.inverter_controller
.InverterController.tick, then PlantHost), operation for operation, so the bags are the same
bytes (tests/ev_rig/test_tick.py runs both). What it does not cover, it declines
(:func:`unsupported`): the runner then runs the Python path tick by tick.

The call stops at the first tick it cannot finish as the Python path would (a non-finite speed
error, a non-finite command, a non-finite plant state) and says which; the runner then raises
the Python path's error (ev_rig.runner._raise_stop: the speed loops' own ``step`` names a
non-finite speed error, the plant its non-finite state).
"""
from __future__ import annotations

import inspect
import struct

import numba
import numpy as np

from ev_common.jit import jit_law_host, jit_nrt
from ev_common.speed_loop import py_min, reference_at
from ev_common.topics import SIDE_WHEELS, SIDES, WHEEL_NAMES
from ev_controllers.dtc import P_T_REF
from ev_controllers.inverter_controller import InverterController
from ev_plant import kernel
from ev_plant.host import COMPUTED_CHANNELS, STATE_SLOTS, PlantHost
from ev_plant.layout import E_CU, N_SAMPLE, OMEGA_W, RD_BRAKE, SM_VDC

#: How the call ended (``status[0]``): every tick done, or the tick it stopped before.
DONE, SPEED_ERROR, BAD_COMMAND, PLANT_NOT_FINITE = 0, 1, 2, 3
_N_CHANNELS = len(STATE_SLOTS)


@jit_law_host
def advance_ticks(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode, period0, n_sub, ts,
                  periods_per_tick, law_l, state_l, params_l, table_l, law_r, state_r,
                  params_r, table_r, loop_l, loop_state_l, loop_params_l, loop_table_l,
                  loop_r, loop_state_r, loop_params_r, loop_table_r, command_l, command_r,
                  side_consts, wheels_of_side, brakes, omega_ref_l, omega_ref_r, rate_l, rate_r,
                  state_slots,
                  computed, last_vdc, overruns, n_ticks, t0_ns, tc_ns, samples,
                  commands_out_l, commands_out_r, wheels_out, states_out, tick_out, status):
    """``n_ticks`` ticks from period ``period0`` (module docstring), in place on the plant's
    arrays (x, sw, brakes, road) and the loops' and laws' states. ``command_l/_r``: each
    controller's law parameters (the command's first part, kept as the controller keeps
    them); ``side_consts``: per side (T_max, G), then B_max; ``wheels_of_side``: the wheel
    index of the left front, left rear, right front, right rear; ``omega_ref_*``, ``rate_*``:
    each side's wheel speed reference at ``t0_ns`` (a vehicle period's start) and its rate over
    the period; ``state_slots`` and
    ``computed``: ev_plant.host.STATE_SLOTS and COMPUTED_CHANNELS. Per tick k the outputs get
    row k: ``commands_out_*`` (law parameters, then the front and rear brake torque),
    ``wheels_out`` (4 wheel speeds, 4 motor torques), ``states_out`` (t_s, then the
    PLANT_STATE_CHANNELS, then the left and right law's state); ``samples`` the tick's
    periods; ``t0_ns``, ``tc_ns``: the first tick's start and the tick (the t_s column).
    ``status``: (how it ended, ticks done, the side it stopped at). Returns the bus
    voltage of the last tick's last period (for the next state row)."""
    n_p = command_l.size
    n_sl = state_l.size
    for k in range(n_ticks):
        # 1. the controllers, on the wheel speeds of the state at the tick's start
        ref_l = reference_at(omega_ref_l, rate_l, k * tc_ns)
        ref_r = reference_at(omega_ref_r, rate_r, k * tc_ns)
        for side in range(2):
            i_f = wheels_of_side[2 * side]
            i_r = wheels_of_side[2 * side + 1]
            omega = 0.5 * (x[OMEGA_W + i_f] + x[OMEGA_W + i_r])
            if side == 0:
                e = ref_l - omega
            else:
                e = ref_r - omega
            if not np.isfinite(e):
                status[0] = SPEED_ERROR
                status[1] = k
                status[2] = side
                return last_vdc
        for side in range(2):
            i_f = wheels_of_side[2 * side]
            i_r = wheels_of_side[2 * side + 1]
            omega = 0.5 * (x[OMEGA_W + i_f] + x[OMEGA_W + i_r])
            if side == 0:
                u = loop_l(loop_state_l, loop_params_l, loop_table_l, ref_l, omega)
                command, hosted, out = command_l, params_l, commands_out_l
            else:
                u = loop_r(loop_state_r, loop_params_r, loop_table_r, ref_r, omega)
                command, hosted, out = command_r, params_r, commands_out_r
            limit = side_consts[2 * side]
            if u >= -limit:
                t_ref = u
                brake = 0.0
            else:
                t_ref = -limit
                brake = side_consts[2 * side + 1] * (-limit - u)
            if not (np.isfinite(t_ref) and np.isfinite(brake)):
                status[0] = BAD_COMMAND
                status[1] = k
                status[2] = side
                return last_vdc
            command[P_T_REF] = t_ref
            command[P_T_REF + 1] = t_ref
            for i in range(n_p):
                hosted[i] = command[i]
                out[k, i] = command[i]
            out[k, n_p] = brake
            out[k, n_p + 1] = brake
            b = py_min(brake, side_consts[4]) if brake != 0.0 else 0.0
            brakes[i_f] = b
            brakes[i_r] = b
        for w in range(4):
            road[RD_BRAKE + w] = brakes[w]
        # 2. the plant's tick
        rows = samples[k * periods_per_tick:(k + 1) * periods_per_tick]
        finite = kernel.advance_tick(x, sw, mp, vp, soc_bp, ocv_v, road, vehicle_mode,
                                     period0 + k * periods_per_tick, periods_per_tick, n_sub,
                                     ts, periods_per_tick, law_l, state_l, params_l, table_l,
                                     law_r, state_r, params_r, table_r, rows)
        if not finite:
            status[0] = PLANT_NOT_FINITE
            status[1] = k
            return last_vdc
        last_vdc = rows[periods_per_tick - 1, SM_VDC]
        kernel.tick_outputs(x, mp, vp, vehicle_mode, tick_out)
        for w in range(4):
            wheels_out[k, w] = x[OMEGA_W + w]
            wheels_out[k, 4 + w] = tick_out[kernel.TO_TORQUE + w]
        row = states_out[k]
        # t_s, as PeriodRecord.add_state writes it: the tick's end t_ns * 1e-9 (an integer
        # below 2^53 converts exactly, so the product is Python's)
        row[0] = (t0_ns + tc_ns * (k + 1)) * 1e-9
        for c in range(state_slots.size):
            row[1 + c] = x[state_slots[c]]
        row[1 + computed[0]] = last_vdc
        row[1 + computed[1]] = x[E_CU] + x[E_CU + 1] + x[E_CU + 2] + x[E_CU + 3]
        row[1 + computed[2]] = tick_out[kernel.TO_MAGNETIC]
        row[1 + computed[3]] = tick_out[kernel.TO_KINETIC]
        row[1 + computed[4]] = tick_out[kernel.TO_KINETIC_BODY]
        row[1 + computed[5]] = tick_out[kernel.TO_DC_LINK]
        row[1 + computed[6]] = overruns
        base = 1 + state_slots.size
        for i in range(n_sl):
            row[base + i] = state_l[i]
        for i in range(state_r.size):
            row[base + n_sl + i] = state_r[i]
    status[0] = DONE
    status[1] = n_ticks
    return last_vdc


#: Where a value of the runner's tick frame comes from (:class:`TickFrames`): per tick k,
#: the sequence numbers k + 1 (the commands, stamped t_k) and k + 2 (the wheels, t_k+1), the
#: stamps' times in ns and their (sec, nanosec), a column of the left or right command or of the
#: wheel outputs.
(SRC_SEQ_A, SRC_SEQ_B, SRC_T_A, SRC_T_B, SRC_STAMP_A, SRC_STAMP_B, SRC_CMD_L, SRC_CMD_R,
 SRC_WHEELS) = range(9)
#: The runner's tick frame, group by group (ev_rig.runner: the left command, the right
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
    """Why these controllers cannot run in the compiled tick (None: they can): a flux strategy
    other than the rated flux (it runs in Python), or a speed loop without a compiled form."""
    for side, c in controllers.items():
        if c.flux is not None:
            return f'the {c.p.flux.strategy} flux strategy runs in Python'
        if getattr(c.speed_loop, 'compiled', None) is None or c.speed_loop.compiled() is None:
            return (f'the {c.p.speed_controller} speed controller of the {side} inverter has no '
                    'compiled form')
    return None


#: Where the arguments of :func:`advance_ticks` that change between calls are.
_PARAMETERS = list(inspect.signature(advance_ticks.py_func).parameters)
_A_PERIOD, _A_OMEGA_REF, _A_LAST_VDC = (_PARAMETERS.index(p) for p in
                                         ('period0', 'omega_ref_l', 'last_vdc'))


class CompiledTick:
    """The arrays of :func:`advance_ticks` for one run: the plant host's, the controllers'
    (fresh, as the runner builds them), and outputs for ``ticks_per_call`` ticks."""

    def __init__(self, host: PlantHost, controllers: dict[str, InverterController],
                 ticks_per_call: int) -> None:
        why = unsupported(controllers)
        if why is not None:
            raise ValueError(f'the compiled tick cannot run these controllers: {why}')
        self.host = host
        self.controllers = controllers
        plant = host.plant
        sim = plant.params.sim
        self._loops = {s: controllers[s].speed_loop.compiled() for s in SIDES}
        laws = [host.laws[s] for s in SIDES]
        for side, law in zip(SIDES, laws):
            law.check_table(controllers[side].law.params)     # once: the table never changes
        n_p = laws[0].params.size
        self.n_ticks = ticks_per_call
        n_cmd = n_p + 2
        self.commands = {s: np.zeros((ticks_per_call, n_cmd)) for s in SIDES}
        self.wheels = np.zeros((ticks_per_call, 8))
        n_state = 1 + _N_CHANNELS + laws[0].state.size + laws[1].state.size
        self.states = np.zeros((ticks_per_call, n_state))
        self.samples = np.zeros((ticks_per_call * sim.periods_per_tick, N_SAMPLE))
        self._tick_out = np.zeros(kernel.N_TICK_OUT)
        self.status = np.zeros(3, dtype=np.int64)
        self._side_consts = np.array([controllers['left']._limit_n_m,
                                      controllers['left']._gear,
                                      controllers['right']._limit_n_m,
                                      controllers['right']._gear,
                                      plant.params.vehicle.brake_torque_max_n_m])
        index = {w: i for i, w in enumerate(WHEEL_NAMES)}
        self._wheels_of_side = np.array([index[w] for s in SIDES for w in SIDE_WHEELS[s]],
                                        dtype=np.int64)
        self._slots = np.ascontiguousarray(STATE_SLOTS, dtype=np.int64)
        self._computed = np.array(COMPUTED_CHANNELS, dtype=np.int64)
        self._entry = None

    def compile(self, driver: list[float]) -> None:
        """Compile :func:`advance_ticks` for this run's laws and loops now (no tick is run),
        so that the first vehicle period runs at full speed."""
        self.advance(0, driver, (0.0, 0.0), (0.0, 0.0), 0, 0)

    def advance(self, n_ticks: int, driver: list[float], ref_left: tuple[float, float],
                ref_right: tuple[float, float], t0_ns: int, tc_ns: int) -> tuple[int, int]:
        """Up to ``n_ticks`` (<= ticks_per_call) ticks with the road of ``driver`` and the
        sides' (wheel speed reference, rate) of the vehicle period that starts at ``t0_ns``
        with the first; returns (status, ticks done): the outputs' first rows hold those
        ticks."""
        host, plant = self.host, self.host.plant
        sim = plant.params.sim
        road = plant._road_array(host.road(driver))
        n = min(n_ticks, self.n_ticks)
        if self._entry is None:
            left, right = host.laws['left'], host.laws['right']
            ll, lr = self._loops['left'], self._loops['right']
            # the call's arguments; only those at _A_PERIOD, _A_OMEGA_REF (+0 .. +3) and
            # _A_LAST_VDC (+0 .. +4) change from call to call
            self._args = [
                plant.state, plant.switch_state, plant._mp, plant._vp, plant._soc_bp,
                plant._ocv, road, plant._vehicle_mode, plant.period_index,
                sim.substeps_per_period, sim.ts_s, sim.periods_per_tick, left.fn, left.state,
                left.params, left.table, right.fn, right.state, right.params, right.table,
                ll.fn, ll.state, ll.params, ll.table, lr.fn, lr.state, lr.params, lr.table,
                self.controllers['left'].law.params, self.controllers['right'].law.params,
                self._side_consts, self._wheels_of_side, plant.brake_torque_n_m,
                ref_left[0], ref_right[0], ref_left[1], ref_right[1], self._slots,
                self._computed, host._last_vdc,
                float(host.pacing_overruns), n, t0_ns, tc_ns, self.samples,
                self.commands['left'], self.commands['right'], self.wheels, self.states,
                self._tick_out, self.status]
            # the dispatcher's typing of 51 arguments costs ~50 us a call: once per run
            sig = tuple(numba.typeof(a) for a in self._args)
            advance_ticks.compile(sig)
            self._entry = advance_ticks.overloads[sig].entry_point
        args = self._args
        args[_A_PERIOD] = plant.period_index
        args[_A_OMEGA_REF] = ref_left[0]
        args[_A_OMEGA_REF + 1] = ref_right[0]
        args[_A_OMEGA_REF + 2] = ref_left[1]
        args[_A_OMEGA_REF + 3] = ref_right[1]
        args[_A_LAST_VDC] = host._last_vdc
        args[_A_LAST_VDC + 1] = float(host.pacing_overruns)
        args[_A_LAST_VDC + 2] = n
        args[_A_LAST_VDC + 3] = t0_ns
        args[_A_LAST_VDC + 4] = tc_ns
        host._last_vdc = self._entry(*args)
        done = int(self.status[1])
        plant.period_index += done * sim.periods_per_tick
        if done:    # the last tick's outputs: those of the plant's state now
            host._out[:] = self._tick_out
        return int(self.status[0]), done

    def stopped_side(self) -> str:
        """The side the last call stopped at (SPEED_ERROR, BAD_COMMAND)."""
        return SIDES[int(self.status[2])]

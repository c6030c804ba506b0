"""The plant as its node runs it in tick mode: the core behind the plant node and the composed
runner (both call exactly this).

Per control tick: the road from the driver's command, the two inverter controllers' law
commands (law name and parameter vector), one batched advance, and the outputs in the shape of
the topic contract (:mod:`ev_common.topics`). In tick mode the plant *hosts* each inverter's
switching law: it owns the law's state and evaluates the law every Ts with the parameters the
controller sent for the tick.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from ev_common.jit import jit_inline
from ev_common.switching import LawError, SwitchingLaw
from ev_common.topics import (
    BRAKE_CHANNELS,
    DRIVER_CHANNELS,
    PLANT_STATE_CHANNELS,
    SIDE_WHEELS,
    SIDES,
    SURFACE_NAMES,
    WHEEL_NAMES,
)
from ev_plant import kernel
from ev_plant.layout import (
    DISTANCE,
    E_BATT_LOSS,
    E_BRAKE,
    E_CHEM,
    E_CU,
    E_EXT,
    E_FE,
    E_FRICTION,
    E_GRADE,
    E_INV_COND,
    E_INV_SW,
    E_ROAD,
    E_TERM_IN,
    E_TERM_OUT,
    E_TYRE,
    HEADING,
    N_COMM,
    OMEGA_W,
    POS_X,
    POS_Y,
    SM_VDC,
    SOC,
    TH_F,
    TH_HS,
    TH_LEG_DIODE,
    TH_LEG_IGBT,
    TH_R,
    TH_W,
    TRIP_CAUSE,
    TRIP_LEG,
    V_C,
    VX,
    VY,
    YAW_RATE,
)
from ev_plant.mechanics import SURFACES
from ev_plant.params import MagicFormulaParams, PlantParams
from ev_plant.plant import Plant, PlantError, RoadInput, Samples

#: law name -> a fresh law of that kind (its parameters are replaced every tick)
LawFactory = Callable[[str], SwitchingLaw]

_I_SPEED, _I_STEER, _I_GRADE, _I_SURFACE = (DRIVER_CHANNELS.index(c) for c in (
    'speed_reference_m_per_s', 'steering_angle_rad', 'grade_rad',
    f'surface_index_{WHEEL_NAMES[0]}'))
assert DRIVER_CHANNELS[_I_SURFACE:] == tuple(f'surface_index_{w}' for w in WHEEL_NAMES)
#: State slot of each PLANT_STATE_CHANNELS entry; the computed channels get a placeholder slot.
_STATE_SLOTS = np.array([DISTANCE, SOC, SOC, VX, VY, YAW_RATE, POS_X, POS_Y, HEADING, E_CHEM,
                         E_BATT_LOSS, E_TERM_OUT, E_TERM_IN, E_CU, E_FRICTION, E_ROAD, E_GRADE,
                         E_TYRE, E_EXT, SOC, SOC, E_BRAKE, SOC, SOC,
                         *range(N_COMM, N_COMM + 6), E_INV_COND, E_INV_SW, E_FE, SOC,
                         *range(TH_W, TH_W + 4), *range(TH_R, TH_R + 4),
                         *range(TH_F, TH_F + 4), *range(TH_LEG_IGBT, TH_LEG_IGBT + 6),
                         *range(TH_LEG_DIODE, TH_LEG_DIODE + 6), TH_HS, TH_HS + 1,
                         *range(TRIP_CAUSE, TRIP_LEG + 2)])
_I_VDC, _I_CU, _I_MAG, _I_KIN, _I_KIN_BODY, _I_DC_LINK, _I_OVERRUNS = (
    PLANT_STATE_CHANNELS.index(c) for c in (
        'v_dc_v', 'copper_loss_j', 'magnetic_energy_j', 'kinetic_energy_j',
        'body_kinetic_energy_j', 'dc_link_energy_j', 'pacing_overruns'))
#: The number of PLANT_STATE_CHANNELS (a /plant/state row: t_s, these, the laws' states).
N_STATE_CHANNELS = len(PLANT_STATE_CHANNELS)


@jit_inline
def state_row(x, last_vdc_v, tick_out, pacing_overruns, row):
    """The PLANT_STATE_CHANNELS of state ``x`` into ``row``: the state's slots, the computed
    channels (v_dc_v: the bus at the start of the tick's last switching period; copper loss
    summed over the motors; the energies of ``tick_out``, ev_plant.kernel.tick_outputs)."""
    for c in range(_STATE_SLOTS.size):
        row[c] = x[_STATE_SLOTS[c]]
    row[_I_VDC] = last_vdc_v
    row[_I_CU] = x[E_CU] + x[E_CU + 1] + x[E_CU + 2] + x[E_CU + 3]
    row[_I_MAG] = tick_out[kernel.TO_MAGNETIC]
    row[_I_KIN] = tick_out[kernel.TO_KINETIC]
    row[_I_KIN_BODY] = tick_out[kernel.TO_KINETIC_BODY]
    row[_I_DC_LINK] = tick_out[kernel.TO_DC_LINK]
    row[_I_OVERRUNS] = pacing_overruns


#: Wheel index (fl fr rl rr) of each side's (front, rear) brake channel.
_BRAKE_WHEELS = {side: tuple(WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side]) for side in SIDES}
assert len(_STATE_SLOTS) == len(PLANT_STATE_CHANNELS)


class PlantHost:
    """A :class:`Plant` with hosted switching laws and the contract's inputs and outputs."""

    def __init__(self, params: PlantParams, law_factory: LawFactory) -> None:
        self.plant = Plant(params)
        self._law_factory = law_factory
        self.laws: dict[str, SwitchingLaw | None] = {side: None for side in SIDES}
        self.law_names: dict[str, str] = {side: '' for side in SIDES}
        self._roads: dict[tuple, RoadInput] = {}
        #: the present state's outputs (ev_plant.kernel.tick_outputs), as wheel_outputs left
        #: them (a compiled host writes them after its last tick)
        self.tick_out = np.zeros(kernel.N_TICK_OUT)
        #: the bus voltage at the start of the last tick's last switching period (V); at the
        #: start, before any period has run, the initial bus
        self.last_vdc_v = float(self.plant.state[V_C])
        #: ticks of a run paced at real time that started late (the plant node counts them)
        self.pacing_overruns = 0

    @property
    def params(self) -> PlantParams:
        return self.plant.params

    def road(self, driver: Sequence[float]) -> RoadInput:
        """RoadInput of a /driver/command channel vector (cached: routes repeat few roads)."""
        key = (driver[_I_STEER], driver[_I_GRADE], *driver[_I_SURFACE:_I_SURFACE + 4])
        road = self._roads.get(key)
        if road is None:
            tyres = []
            for wheel, value in zip(WHEEL_NAMES, key[2:]):
                idx = int(value) if math.isfinite(value) else -1
                if idx != value or not 0 <= idx < len(SURFACE_NAMES):
                    raise PlantError(f'driver command: surface_index_{wheel} {value!r} is not '
                                     f'one of 0..{len(SURFACE_NAMES) - 1} '
                                     f'({", ".join(SURFACE_NAMES)})')
                name = SURFACE_NAMES[idx]
                tyres.append(self.params.tyre if name == 'default'
                             else MagicFormulaParams(*SURFACES[name]))
            if not (math.isfinite(key[0]) and math.isfinite(key[1])):
                raise PlantError(f'driver command: non-finite steering or grade {key[:2]}')
            road = RoadInput(tuple(tyres), grade_rad=float(key[1]),
                             steering_angle_rad=float(key[0]))
            self._roads[key] = road
        return road

    def set_brake_command(self, side: str, command: Sequence[float]) -> None:
        """The brake torques at the end of an inverter controller's command (BRAKE_CHANNELS),
        for the side's front and rear wheel; switching exchange mode needs only these."""
        front, rear = command[-2], command[-1]
        i_f, i_r = _BRAKE_WHEELS[side]
        brakes = self.plant.brake_torque_n_m
        if front == 0.0 and rear == 0.0:
            # the common case (the motors brake alone): valid by inspection (NaN != 0)
            brakes[i_f] = brakes[i_r] = 0.0
            return
        try:
            for wheel, torque in ((i_f, front), (i_r, rear)):
                self.plant.set_brake(wheel, float(torque))
        except PlantError as exc:
            raise PlantError(f'inverter {side} ({", ".join(BRAKE_CHANNELS)}): {exc}') from None

    def set_law_command(self, side: str, law_name: str, command: Sequence[float]) -> None:
        """The inverter controller's command for this tick: its law, the law's parameters and
        the two brake torques (ev_controllers.inverter_controller.command_names)."""
        law = self.laws[side]
        if law is None or self.law_names[side] != law_name:
            law = self._law_factory(law_name)
            self.laws[side] = law
            self.law_names[side] = law_name
        n_brake = len(BRAKE_CHANNELS)
        if len(command) != law.params.size + n_brake:
            raise PlantError(f'inverter {side}: law {law_name!r} takes {law.params.size} '
                             f'parameters and {n_brake} brake torques, the command has '
                             f'{len(command)} values')
        params = command[:-n_brake]
        self.set_brake_command(side, command)
        try:
            law.check_table(params)
        except LawError as exc:
            raise PlantError(f'inverter {side}: {exc}') from None
        law.params[:] = params
        # one reduction instead of an elementwise test: any NaN or inf makes the sum non-finite
        if not math.isfinite(law.params.sum()):
            bad = np.flatnonzero(~np.isfinite(law.params)).tolist()
            law.params[:] = 0.0
            self.laws[side] = None
            raise PlantError(f'inverter {side}: command for law {law_name!r} has non-finite '
                             f'parameters at {bad}; not integrated')

    def prepare(self, law_name: str, driver: Sequence[float], compile: bool = True) -> None:
        """Host a fresh law ``law_name`` on both sides and compile the kernel for it, so that the
        first tick runs at full speed (its parameters arrive with the first commands);
        ``compile=False``: only host them (a caller that compiles its own entry)."""
        for side in SIDES:
            self.laws[side] = self._law_factory(law_name)
            self.law_names[side] = law_name
        if compile:
            self.plant.compile(self.laws['left'], self.laws['right'], self.road(driver))

    def step(self, driver: Sequence[float]) -> Samples:
        """Advance one tick with the road of ``driver`` and the laws' present commands."""
        missing = [s for s in SIDES if self.laws[s] is None]
        if missing:
            raise PlantError(f'no law command from inverter controller(s) {missing}')
        samples = self.plant.advance(self.laws['left'], self.laws['right'], self.road(driver))
        self.tick_done(samples.array)
        return samples

    def tick_done(self, samples: np.ndarray) -> None:
        """Note a finished tick's samples (the bus voltage of /plant/state comes from them);
        switching exchange mode, which advances period by period, calls this itself."""
        self.last_vdc_v = float(samples[-1, SM_VDC])

    def wheel_outputs(self) -> tuple[np.ndarray, np.ndarray]:
        """(wheel speeds rad/s, motor torques N m), fl fr rl rr, of the present state."""
        self.plant.tick_outputs(out=self.tick_out)
        return (self.plant.state[OMEGA_W:OMEGA_W + 4].copy(),
                self.tick_out[kernel.TO_TORQUE:4].copy())

    def state_channels(self, law_states: Sequence[Sequence[float]] | None = None
                       ) -> list[float]:
        """Values of the /plant/state channels (call after :meth:`wheel_outputs`): the
        PLANT_STATE_CHANNELS, then the left and the right law's state, the hosted laws' unless
        ``law_states`` gives them (switching exchange mode: the controllers host the laws).
        v_dc_v is the bus at the start of the tick's last switching period (before the first
        tick: the initial bus voltage)."""
        row = np.empty(N_STATE_CHANNELS)
        state_row(self.plant.state, self.last_vdc_v, self.tick_out, float(self.pacing_overruns),
                  row)
        values = row.tolist()
        if law_states is None:
            law_states = [self.laws[side].state.tolist() for side in SIDES]
        for state in law_states:
            values.extend(state)
        return values



class PeriodRecord:
    """What the plant sends once per vehicle period, collected tick by tick: the /plant/state
    rows (t_s, then the state channels of :meth:`PlantHost.state_channels`) and the
    /plant/samples rows of the period's switching periods. The plant node and the composed
    runner both fill one, so their messages are built the same way."""

    def __init__(self, ticks_per_period: int, periods_per_tick: int, sample_fields: int
                 ) -> None:
        self._samples = np.zeros((ticks_per_period * periods_per_tick, sample_fields))
        self._rows = 0
        self._states: list[list[float]] = []

    def add_state(self, t_ns: int, channels: Sequence[float]) -> None:
        """The state at the end of a tick (t_ns: the tick's end)."""
        self._states.append([t_ns * 1e-9, *channels])

    def add_samples(self, rows: np.ndarray) -> None:
        """A tick's samples (a run that does not record them need not add them)."""
        n = rows.shape[0]
        self._samples[self._rows:self._rows + n] = rows
        self._rows += n

    def take_states(self) -> np.ndarray | None:
        """The state rows so far (None if there are none), and start again."""
        if not self._states:
            return None
        rows = np.array(self._states)
        self._states.clear()
        return rows

    def take_samples(self) -> np.ndarray | None:
        """The sample rows so far (None if none were added), and start again."""
        if not self._rows:
            return None
        rows, self._rows = self._samples[:self._rows], 0
        return rows

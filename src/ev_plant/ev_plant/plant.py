"""The plant as a Python object: parameters packed once, state, and one call per control tick.

    plant = Plant(load_plant_params())
    result = plant.advance(law_left, law_right, RoadInput.flat(plant.params.tyre))

The heavy lifting is :func:`ev_plant.kernel.advance_tick`; this module adds validation, time
keeping by integer period count (no accumulated rounding), and the energy ledger.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable, NamedTuple

import numba
import numpy as np

from ev_common.switching import SwitchingLaw
from ev_plant import kernel
from ev_plant.battery import open_circuit_voltage, pack_battery
from ev_plant.layout import (
    AX_FILT,
    AY_FILT,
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
    N_MEAS,
    N_ROAD,
    N_SAMPLE,
    N_STATE,
    OMEGA_W,
    RD_BRAKE,
    RD_COS_GRADE,
    RD_COS_STEER,
    RD_EXT_TORQUE,
    RD_GRADE,
    RD_SIN_GRADE,
    RD_SIN_STEER,
    RD_STEER,
    RD_TYRE,
    RD_WIND,
    SAMPLE_INDEX,
    SOC,
    TH_F,
    TH_R,
    TH_W,
    TRIP_CAUSE,
    TRIP_LEG,
    TRIP_T,
    TRIP_VALUE,
    V_C,
    V_DC_MEAN,
    VX,
)
from ev_plant.mechanics import normal_loads, pack_vehicle
from ev_plant.motor import pack_motor
from ev_plant.motor_thermal import pack_thermal
from ev_plant.params import MagicFormulaParams, PlantParams
from ev_plant.power_thermal import init_power_thermal
from ev_plant.protection import TripEvent, pack_protection, trip_events


class PlantError(RuntimeError):
    """The plant cannot go on: non-finite state, bad input or a misbehaving law."""


@dataclasses.dataclass(frozen=True)
class RoadInput:
    """What the road and the driver impose on the plant for one tick.

    ``grade_rad`` > 0 uphill; ``steering_angle_rad`` front road-wheel angle, > 0 turns right;
    ``wind_speed_m_per_s`` > 0 is a tail wind; ``tyre`` magic-formula coefficients per wheel
    (fl, fr, rl, rr); ``external_wheel_torque_n_m`` torques applied at the wheels by something
    other than the motors (a load machine, a disturbance), > 0 driving forward.
    """

    tyre: tuple[MagicFormulaParams, MagicFormulaParams, MagicFormulaParams, MagicFormulaParams]
    grade_rad: float = 0.0
    steering_angle_rad: float = 0.0
    wind_speed_m_per_s: float = 0.0
    external_wheel_torque_n_m: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @classmethod
    def flat(cls, tyre: MagicFormulaParams, **kwargs) -> 'RoadInput':
        """Flat, straight road with the same tyre/surface at every wheel."""
        return cls(tyre=(tyre,) * 4, **kwargs)

    @functools.cached_property
    def packed(self) -> np.ndarray:
        """The kernel's road array (layout ``RD_*``), built once per RoadInput."""
        road = np.zeros(N_ROAD)
        road[RD_GRADE] = self.grade_rad
        road[RD_STEER] = self.steering_angle_rad
        road[RD_WIND] = self.wind_speed_m_per_s
        for i, t in enumerate(self.tyre):
            road[RD_TYRE + 4 * i:RD_TYRE + 4 * i + 4] = (t.b, t.c, t.d, t.e)
        road[RD_EXT_TORQUE:RD_EXT_TORQUE + 4] = self.external_wheel_torque_n_m
        road[RD_COS_GRADE], road[RD_SIN_GRADE] = math.cos(self.grade_rad), math.sin(self.grade_rad)
        road[RD_COS_STEER] = math.cos(self.steering_angle_rad)
        road[RD_SIN_STEER] = math.sin(self.steering_angle_rad)
        if not np.all(np.isfinite(road)):
            raise PlantError(f'road input contains NaN or inf: {self}')
        return road


@dataclasses.dataclass(frozen=True)
class Samples:
    """Per-switching-period samples of one or more ticks (layout ``SAMPLE_FIELDS``)."""

    array: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.array[:, SAMPLE_INDEX[name]]

    def __len__(self) -> int:
        return self.array.shape[0]


@dataclasses.dataclass(frozen=True)
class EnergyLedger:
    """Energy flows between two plant states (J); the balance

    chemical + external = battery_loss + copper + friction + road + grade + tyre + brake
                          + inverter_conduction + inverter_switching + iron
                          + delta_magnetic + delta_kinetic + delta_dc_link + residual

    holds with ``residual`` the integration error.
    """

    chemical_j: float
    external_j: float
    terminal_out_j: float
    terminal_in_j: float
    battery_loss_j: float
    copper_j: float
    friction_j: float
    road_j: float
    grade_j: float
    tyre_j: float
    brake_j: float
    delta_magnetic_j: float
    delta_kinetic_j: float
    delta_dc_link_j: float
    inverter_conduction_j: float
    inverter_switching_j: float
    iron_j: float

    @property
    def residual_j(self) -> float:
        return (self.chemical_j + self.external_j - self.battery_loss_j - self.copper_j
                - self.friction_j - self.road_j - self.grade_j - self.tyre_j - self.brake_j
                - self.inverter_conduction_j - self.inverter_switching_j - self.iron_j
                - self.delta_magnetic_j - self.delta_kinetic_j - self.delta_dc_link_j)


class KernelArrays(NamedTuple):
    """The plant's arrays in the kernel's argument order (:meth:`Plant.arrays`): the state
    (layout ``ev_plant.layout``), the six switch states, the packed motors (one row per
    wheel), vehicle and battery, the road (with the brakes) and the brake torque commands of
    the wheels (N m)."""

    state: np.ndarray
    switch_state: np.ndarray
    motors: np.ndarray
    vehicle: np.ndarray
    soc_breakpoints: np.ndarray
    ocv_v: np.ndarray
    road: np.ndarray
    brake_torque_n_m: np.ndarray


class Plant:
    """Four induction motors on two shared inverters, battery and mechanics, advanced per tick.
    Each wheel has its own motor parameters and tyre radius (PlantParams.motors, wheel_radii_m).
    """

    def __init__(self, params: PlantParams) -> None:
        self.params = params
        self._mp = np.ascontiguousarray(np.stack([
            pack_motor(m, r) for m, r in zip(params.motors, params.wheel_radii_m)]))
        for row, m in zip(self._mp, params.motors):
            pack_thermal(row, m, params.motor_thermal, params.sim.tc_s)
        self._radii_m = np.array(params.wheel_radii_m)
        self._vp = pack_vehicle(params.vehicle, params.battery, params.inverter,
                                params.inverter_thermal)
        pack_protection(params.protection, params.sim.h_s, params.motors, self._vp)
        self._soc_bp, self._ocv = pack_battery(params.battery)
        self._vehicle_mode = int(params.sim.mechanics == 'vehicle')
        self.state = np.zeros(N_STATE)
        self.state[SOC] = params.battery.soc_initial
        # the bus at rest: no current, so the open-circuit voltage
        self.state[V_C] = open_circuit_voltage(params.battery.soc_initial, self._soc_bp,
                                               self._ocv)
        self.state[V_DC_MEAN] = self.state[V_C]
        for slot in (TH_W, TH_R, TH_F):
            self.state[slot:slot + 4] = params.motor_thermal.ambient_temperature_degc
        init_power_thermal(self.state, self._vp)
        self.switch_state = np.zeros(6, dtype=np.int64)
        self.period_index = 0
        self._initial_state = self.state.copy()
        self._entry_points: dict = {}
        #: the kernel's road array of the present tick: the road's, with the brake torques
        self._road = np.zeros(N_ROAD)
        self.brake_torque_n_m = np.zeros(4)

    @property
    def vehicle_mode(self) -> int:
        """1 in vehicle mechanics, 0 in motor_only (the kernel's switch)."""
        return self._vehicle_mode

    @property
    def time_s(self) -> float:
        return self.period_index * self.params.sim.ts_s

    def set_speed(self, speed_m_per_s: float) -> None:
        """Initial condition: car (and every wheel, rolling without slip) at the given speed."""
        self.state[OMEGA_W:OMEGA_W + 4] = speed_m_per_s / self._radii_m
        if self._vehicle_mode:
            self.state[VX] = speed_m_per_s
        self._initial_state = self.state.copy()

    def advance(self, law_left: SwitchingLaw, law_right: SwitchingLaw, road: RoadInput,
                n_ticks: int = 1) -> Samples:
        """Advance ``n_ticks`` control ticks with the given laws and road; return the samples."""
        return self.advance_periods(law_left, law_right, road,
                                    n_ticks * self.params.sim.periods_per_tick)

    def set_brake(self, wheel: int, torque_n_m: float) -> None:
        """Friction-brake torque command of one wheel (0..3: fl fr rl rr; N m at the wheel,
        >= 0), held until changed; a command beyond ``brake_torque_max_n_m`` saturates there."""
        if not (math.isfinite(torque_n_m) and torque_n_m >= 0.0):
            raise PlantError(f'brake torque of wheel {wheel} must be finite and >= 0 (N m), '
                             f'got {torque_n_m!r}; not integrated')
        self.brake_torque_n_m[wheel] = min(torque_n_m, self.params.vehicle.brake_torque_max_n_m)

    def _road_array(self, road: RoadInput) -> np.ndarray:
        self._road[:] = road.packed
        self._road[RD_BRAKE:RD_BRAKE + 4] = self.brake_torque_n_m
        return self._road

    def arrays(self, road: RoadInput) -> KernelArrays:
        """The arrays the kernel works on, the plant's own (not copies), with the road array
        set for ``road`` and the present brake torques: what a compiled host of the plant
        (ev_rig.compose.tick) passes to :func:`ev_plant.kernel.advance_tick`."""
        return KernelArrays(self.state, self.switch_state, self._mp, self._vp, self._soc_bp,
                            self._ocv, self._road_array(road), self.brake_torque_n_m)

    def advance_periods(self, law_left: SwitchingLaw, law_right: SwitchingLaw, road: RoadInput,
                        n_periods: int) -> Samples:
        """Advance ``n_periods`` switching periods (switching exchange mode steps one)."""
        samples = np.empty((n_periods, N_SAMPLE))
        args = self._kernel_args(self._road_array(road), n_periods, law_left, law_right, samples)
        finite = self._entry_point(law_left.fn, law_right.fn, args)(*args)
        self.period_index += n_periods
        if not finite:
            raise self.non_finite_error()
        return Samples(samples)

    def trips(self) -> tuple[TripEvent, ...]:
        """The inverters' trips so far (ev_plant.protection), in time order."""
        x = self.state
        return trip_events(x[TRIP_CAUSE:TRIP_CAUSE + 2], x[TRIP_T:TRIP_T + 2],
                           x[TRIP_VALUE:TRIP_VALUE + 2], x[TRIP_LEG:TRIP_LEG + 2])

    @property
    def tripped(self) -> int:
        """How many inverters have tripped so far (0, 1 or 2): a check per tick costs no
        more than this, :meth:`trips` says which and why."""
        return int(np.count_nonzero(self.state[TRIP_CAUSE:TRIP_CAUSE + 2]))

    @property
    def stopped_by_trip(self) -> bool:
        """True when an inverter tripped and the protection says the run stops there
        (``protection.on_trip: stop``)."""
        return self.params.protection.on_trip == 'stop' and self.tripped > 0

    def non_finite_error(self) -> PlantError:
        """The error of a state that became non-finite: which slots, by when."""
        bad = np.flatnonzero(~np.isfinite(self.state))
        return PlantError(f'plant state became non-finite (slots {bad.tolist()}) by '
                          f't = {self.time_s:.6f} s')

    def compile(self, law_left: SwitchingLaw, law_right: SwitchingLaw, road: RoadInput) -> None:
        """Compile the kernel for this pair of laws now (a run's first tick would otherwise
        pay it, ~2 s: ev_common.jit.jit_law_host), without advancing."""
        args = self._kernel_args(road.packed, 0, law_left, law_right, np.empty((0, N_SAMPLE)))
        self._entry_point(law_left.fn, law_right.fn, args)

    def _kernel_args(self, road: np.ndarray, n_periods: int, law_left: SwitchingLaw,
                     law_right: SwitchingLaw, samples: np.ndarray) -> tuple:
        """The arguments of :func:`ev_plant.kernel.advance_tick` for the present state."""
        sim = self.params.sim
        return (self.state, self.switch_state, self._mp, self._vp, self._soc_bp, self._ocv, road,
                self._vehicle_mode, self.period_index, n_periods, sim.substeps_per_period,
                sim.ts_s, sim.periods_per_tick, law_left.fn, law_left.state, law_left.params,
                law_left.table, law_right.fn, law_right.state, law_right.params,
                law_right.table, samples)

    def _entry_point(self, fn_left: Callable, fn_right: Callable, args: tuple) -> Callable:
        """The compiled kernel for this pair of laws, without the dispatcher's per-call typing.

        Resolving argument types costs ~10 us per call, as much as a whole tick of the kernel;
        the types are fixed by this class (float64 arrays, Python ints and floats), so they are
        resolved once per pair of laws through the dispatcher and then reused.
        """
        key = (fn_left, fn_right)
        entry = self._entry_points.get(key)
        if entry is None:
            sig = tuple(numba.typeof(a) for a in args)
            kernel.advance_tick.compile(sig)
            entry = kernel.advance_tick.overloads[sig].entry_point
            self._entry_points[key] = entry
        return entry

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What each inverter's controller measures at the start of the next switching period
        (layout ``MS_*``), exactly as the kernel computes it before calling the laws."""
        meas_l, meas_r = np.empty(N_MEAS), np.empty(N_MEAS)
        kernel.measure(self.state, self.switch_state, self._mp, self._vp, self._soc_bp,
                       self._ocv, self.period_index * self.params.sim.ts_s, meas_l, meas_r,
                       np.zeros(kernel.N_WORK))
        return meas_l, meas_r

    def hold_vector(self, road: RoadInput, seconds: float) -> None:
        """Integrate ``seconds`` with the present switching state held (V0 from rest: inverters
        off) at the configured substep, without laws or samples: for mechanics-only studies."""
        h = self.params.sim.h_s
        kernel.integrate_fixed_vector(self.state, self.switch_state, self._mp, self._vp,
                                      self._soc_bp, self._ocv, self._road_array(road),
                                      self._vehicle_mode,
                                      h, int(round(seconds / h)))
        if not np.all(np.isfinite(self.state)):
            raise PlantError('plant state became non-finite while the vector was held')

    # --- derived outputs (computed from the state, never stored) -----------------------------
    def wheel_speeds_rad_per_s(self) -> np.ndarray:
        return self.state[OMEGA_W:OMEGA_W + 4].copy()

    def vehicle_speed_m_per_s(self) -> float:
        """Body speed in vehicle mode; mean wheel surface speed in motor_only mode."""
        if self._vehicle_mode:
            return float(self.state[VX])
        return float(np.mean(self.state[OMEGA_W:OMEGA_W + 4] * self._radii_m))

    def distance_m(self) -> float:
        return float(self.state[DISTANCE])

    def normal_loads_n(self, road: RoadInput) -> np.ndarray:
        out = np.zeros(4)
        normal_loads(self.state[AX_FILT], self.state[AY_FILT], math.cos(road.grade_rad),
                     math.sin(road.grade_rad), self._vp, out)
        return out

    def tick_outputs(self, x: np.ndarray | None = None, out: np.ndarray | None = None
                     ) -> np.ndarray:
        """Motor torques, magnetic and kinetic energy of state ``x`` (layout
        ``kernel.TO_*``, formulas in :func:`ev_plant.kernel.tick_outputs`)."""
        x = self.state if x is None else x
        out = np.zeros(kernel.N_TICK_OUT) if out is None else out
        kernel.tick_outputs(x, self._mp, self._vp, self._vehicle_mode, out)
        return out

    def magnetic_energy_j(self, x: np.ndarray | None = None) -> float:
        """W = 0.75 sum (psi_s . i_s + psi_r . i_r): 1/2 i^T L i with the 3/2 of alpha-beta."""
        return float(self.tick_outputs(x)[kernel.TO_MAGNETIC])

    def kinetic_energy_j(self, x: np.ndarray | None = None) -> float:
        """Rotating parts at the wheels, plus the body's translation and yaw in vehicle mode."""
        return float(self.tick_outputs(x)[kernel.TO_KINETIC])

    def energy_ledger(self, since: np.ndarray | None = None) -> EnergyLedger:
        """Energy flows from state ``since`` (default: the initial state) to now."""
        x0 = self._initial_state if since is None else since
        x1 = self.state
        d = x1 - x0
        return EnergyLedger(
            chemical_j=float(d[E_CHEM]), external_j=float(d[E_EXT]),
            terminal_out_j=float(d[E_TERM_OUT]), terminal_in_j=float(d[E_TERM_IN]),
            battery_loss_j=float(d[E_BATT_LOSS]), copper_j=float(np.sum(d[E_CU:E_CU + 4])),
            friction_j=float(d[E_FRICTION]), road_j=float(d[E_ROAD]), grade_j=float(d[E_GRADE]),
            tyre_j=float(d[E_TYRE]), brake_j=float(d[E_BRAKE]),
            delta_magnetic_j=self.magnetic_energy_j(x1) - self.magnetic_energy_j(x0),
            delta_kinetic_j=self.kinetic_energy_j(x1) - self.kinetic_energy_j(x0),
            delta_dc_link_j=float(self.tick_outputs(x1)[kernel.TO_DC_LINK]
                                  - self.tick_outputs(x0)[kernel.TO_DC_LINK]),
            inverter_conduction_j=float(d[E_INV_COND]), inverter_switching_j=float(d[E_INV_SW]),
            iron_j=float(d[E_FE]))

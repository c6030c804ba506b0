"""The analysis' data types: a run's decoded topics (RunData, what load_run reads from a
bag) and its metrics (RunMetrics with its motors' MotorMetrics, step responses and junction
figures), as frozen records; ev_rig.analysis.metrics computes them, ev_rig.analysis.plots draws
them, and neither imports the other."""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping

import numpy as np

from ev_common.bag import BagError
from ev_common.topics import SIDES
from ev_rig.analysis.energy import EnergyBreakdown


@dataclasses.dataclass(frozen=True)
class StepResponse:
    wheel: str
    t_step_s: float
    from_rad_per_s: float
    to_rad_per_s: float
    rise_time_s: float
    overshoot_percent: float
    steady_state_error_percent: float


@dataclasses.dataclass(frozen=True)
class MotorMetrics:
    wheel: str
    steps: tuple[StepResponse, ...]
    steady_state_error_percent: float
    torque_ripple_rms_n_m: float
    torque_ripple_p2p_n_m: float
    torque_outside_band_fraction: float
    torque_max_beyond_band_n_m: float
    flux_ripple_rms_wb: float
    flux_ripple_p2p_wb: float
    flux_mean_wb: float
    master_fraction: float
    estimator_flux_error_rms_wb: float
    torque_saturated_s: float
    saturation_intervals_s: tuple[tuple[float, float], ...]
    #: copper loss over the recorded switching periods (J), split by current component in the
    #: rotor-flux frame (ev_rig.analysis.energy.copper_loss_split_j): magnetising, torque-producing
    copper_loss_magnetising_j: float = math.nan
    copper_loss_torque_j: float = math.nan
    #: the motor's thermal network (ev_plant.motor_thermal): the peak winding and cage
    #: temperatures (degC) and the time the winding spent above its insulation limit (s);
    #: NaN for a bag recorded without them
    winding_temperature_peak_degc: float = math.nan
    rotor_temperature_peak_degc: float = math.nan
    winding_above_limit_s: float = math.nan
    #: the largest stator current amplitude |i_s| over the recorded switching periods (A, a
    #: phase current's peak); with the controllers' current limit (ev_controllers.dtc, step
    #: 6): the time its torque reference passed the law's limit (s, ticks), the least
    #: derating factor, and the vectors its inverter's limit overrode (the side's count)
    current_peak_a: float = math.nan
    torque_limited_s: float = math.nan
    derating_min: float = math.nan
    current_overrides: float = math.nan


@dataclasses.dataclass(frozen=True)
class JunctionFigures:
    """One inverter leg's junctions over a run: the peak of its hotter IGBT and hotter diode
    (degC), the time either was above the plant's junction limit (s), and its inverter's
    heatsink peak (degC)."""

    side: str
    leg: str
    igbt_peak_degc: float
    diode_peak_degc: float
    above_limit_s: float
    heatsink_peak_degc: float


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    bag: str
    route: str
    mechanics: str
    torque_controller: str
    speed_controller: str
    duration_s: float
    distance_m: float
    torque_band_n_m: float
    flux_reference_wb: float
    torque_limit_n_m: float
    wheel_radius_m: float
    motors: tuple[MotorMetrics, ...]
    energy_drawn_j: float
    energy_returned_j: float
    energy_net_j: float
    energy_chemical_j: float
    vehicle_speed_error_max_km_per_h: float
    #: (start s, end s, largest excursion beyond the band km/h) of each excursion
    vehicle_speed_excursions: tuple[tuple[float, float, float], ...]
    speed_band: str
    energy: EnergyBreakdown
    energy_by_phase: tuple[EnergyBreakdown, ...]
    #: (simulated tractive work, closed-form road-load work of the trace) in J, vehicle mode
    tractive_check_j: tuple[float, float]
    brake_torque_max_n_m: float
    #: commutations per second of each leg (a, b, c) of the left and the right inverter; NaN
    #: for a bag without the counts
    commutations_per_s: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (math.nan,) * 3, (math.nan,) * 3)
    #: the controllers' flux strategy (ev_controllers.flux); flux_reference_wb is its ceiling
    flux_strategy: str = 'rated'
    #: the controllers' stator current limit per motor (A; 0: none)
    current_limit_a: float = 0.0
    #: each inverter leg's junctions (ev_plant.power_thermal) where the bag has them coupled
    #: to the losses; empty otherwise
    junctions: tuple['JunctionFigures', ...] = ()
    #: the inverters' trips (ev_plant.protection.TripEvent), in time order; empty: none (or a
    #: bag without the protection's channels)
    trips: tuple = ()

    def switching_frequency_hz(self, side: str) -> float:
        """Mean switching frequency of an inverter's legs: commutations per second / 2."""
        return 0.5 * float(np.mean(self.commutations_per_s[SIDES.index(side)]))

    @property
    def energy_net_kwh_per_100km(self) -> float:
        if self.distance_m <= 0:
            return float('nan')
        return self.energy_net_j / 3.6e6 / (self.distance_m / 1e5)

    def headline_step(self, m: MotorMetrics) -> StepResponse | None:
        """The first rising step: the nearest analogue of the paper's start-up response."""
        rising = [s for s in m.steps if s.to_rad_per_s > s.from_rad_per_s]
        return rising[0] if rising else (m.steps[0] if m.steps else None)

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=1)


@dataclasses.dataclass
class RunData:
    """The decoded topics of one bag (SI units, times in s)."""

    metadata: dict
    t_cmd: np.ndarray
    #: the driver's channels at each tick: its vehicle period's, held, but the speed reference,
    #: which is the period's ramp at the tick (ev_common.speed_loop.reference_at)
    driver: dict[str, np.ndarray]
    wheel_ref: np.ndarray            # (ticks, 4) rad/s, fl fr rl rr: the ramp at each tick
    t_plant: np.ndarray
    wheel_speed: np.ndarray          # (ticks + 1, 4)
    wheel_torque: np.ndarray
    state: dict[str, np.ndarray]
    torque_ref: np.ndarray           # (ticks, 4) N m
    #: (ticks, 4) Wb: the stator-flux reference of each motor's law (one per side), from the
    #: command (a flux strategy moves it) or, for a bag without it, the configured constant
    flux_ref: np.ndarray
    brake_torque: np.ndarray         # (ticks, 4) N m at the wheel, commanded
    law_state: dict[str, dict[str, np.ndarray]]
    samples: np.ndarray              # (periods, fields): the recorded ticks' periods only
    sample_fields: list[str]
    sample_tick: np.ndarray          # tick index (into t_cmd) of each sample row
    #: the run's index of t_cmd[0]: 0 for a whole run, a segment's first tick otherwise
    #: (ev_rig.analysis.load.iter_run)
    tick0: int = 0
    #: the plots' detail window (s): set by the analysis (ev_rig.analysis.metrics)
    detail_window_s: tuple[float, float] | None = None

    def sample(self, name: str) -> np.ndarray:
        try:
            return self.samples[:, self.sample_fields.index(name)]
        except ValueError:
            raise BagError(f'samples have no field {name!r}') from None


@dataclasses.dataclass(frozen=True)
class TopicArrays:
    """One recorded topic as arrays (ev_rig.analysis.metrics.topic_arrays): ``t_ns`` the
    messages' stamps (header stamp, the clock's time; /plant/state and /plant/samples: a row's
    ``t_s``, in ns), ``names`` the channels (joint names, or a multi-array's column labels),
    ``fields`` one (rows, channels) array per message field the topic fills: JointState
    ``position``, ``velocity``, ``effort``; a reference ``velocity`` and ``acceleration``; a
    multi-array ``data`` (one row per tick or period, in time order); the clock none. SI
    units, as docs/topics.md gives them."""

    topic: str
    t_ns: np.ndarray
    names: tuple[str, ...]
    fields: Mapping[str, np.ndarray]

    def channel(self, name: str, field: str | None = None) -> np.ndarray:
        """One channel's column (``field``: the one field the topic has, unless named)."""
        if field is None:
            if len(self.fields) != 1:
                raise KeyError(f'{self.topic}: name the field, one of {sorted(self.fields)}')
            (field,) = self.fields
        if name not in self.names:
            raise KeyError(f'{self.topic}: no channel {name!r}; channels: {self.names}')
        return self.fields[field][:, self.names.index(name)]

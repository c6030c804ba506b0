"""Parameters of the controllers: frozen dataclasses with SI units in the field names.

Read from ``ros2_ws/config/controllers.yaml`` (ROS 2 params-file layout, one section per node).
The controllers carry their own *model* of the machine (``r_s_ohm``, ``pole_pairs``): a real drive
controller knows the nameplate and an identified stator resistance, not the plant's truth, so a
mismatch study is a change of this file only.
"""
from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

from ev_common.config import config_dir, load_params, require
from ev_controllers.flux import FluxParams

#: The paper's torque (switching-law) controllers: conventional DTC, fuzzy DTFC, neural DTNC
#: (its studies' grid). Any registered one may be configured (ev_common.plugins).
TORQUE_CONTROLLERS = ('dtc', 'dtfc', 'dtnc')
#: The paper's speed controllers (Table 3): PI, fuzzy PI (FL), neural (ANN).
SPEED_CONTROLLERS = ('pi', 'fl', 'ann')
#: How one inverter's vector is chosen for its two motors (ev_controllers.dtc, step 2): the
#: paper's variable master-slave control, one motor always the master, or the mean of both.
MASTER_STRATEGIES = ('vmsc', 'fixed_front', 'fixed_rear', 'mean', 'max_flux')


def _positive(obj, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        require(value > 0.0, name, f'must be > 0, got {value!r}')


@dataclasses.dataclass(frozen=True)
class SpeedPiParams:
    """Discrete PI speed controller per motor, run every control tick (forward Euler).

    T* = kp e + I,  I[k+1] = I[k] + ki tc e[k] (frozen while T* is saturated in the direction of
    e: clamping anti-windup),  |T*| <= torque_limit_n_m.  e = omega*_wheel - omega_wheel (rad/s).
    """

    kp_n_m_s_per_rad: float
    ki_n_m_per_rad: float
    torque_limit_n_m: float

    def __post_init__(self) -> None:
        _positive(self, 'kp_n_m_s_per_rad', 'torque_limit_n_m')
        require(self.ki_n_m_per_rad >= 0.0, 'ki_n_m_per_rad',
                f'must be >= 0, got {self.ki_n_m_per_rad!r}')


@dataclasses.dataclass(frozen=True)
class IncrementalSpeedParams:
    """An incremental (velocity-form) speed controller run every tick Tc (see :mod:`.speed`):

        T*[k] = clip(T*[k-1] + K_u f(clip(e / E), clip((e[k] - e[k-1]) / DE)), +/- T_max)

    with f a normalised two-input map on [-1, 1]^2 (fuzzy surface or neural net). Near e = 0,
    f ~ a (e_n + de_n), so it acts as a PI with kp = K_u a / DE, ki = K_u a / (E Tc).
    """

    #: E: the speed error (rad/s) at which the error input saturates.
    error_scale_rad_per_s: float
    #: DE: the change of the speed error per tick (rad/s) at which that input saturates.
    error_change_scale_rad_per_s: float
    #: K_u: the torque increment per tick (N m) of a unit map output.
    output_scale_n_m: float
    torque_limit_n_m: float

    def __post_init__(self) -> None:
        _positive(self, 'error_scale_rad_per_s', 'error_change_scale_rad_per_s',
                  'output_scale_n_m', 'torque_limit_n_m')


@dataclasses.dataclass(frozen=True)
class SpeedFlParams(IncrementalSpeedParams):
    """Fuzzy PI speed controller (Mamdani, ev_controllers.fuzzy stage 3)."""

    #: Compiled surface: absolute, or relative to ev_controllers/data.
    surface_file: str


@dataclasses.dataclass(frozen=True)
class SpeedAnnParams(IncrementalSpeedParams):
    """Neural speed controller: a 2-8-1 perceptron trained on the fuzzy PI's map."""

    #: Weights: absolute, or relative to ev_controllers/data.
    weights_file: str


@dataclasses.dataclass(frozen=True)
class DtfcParams:
    """Fuzzy DTC (see :mod:`.dtfc`); estimator, flux reference and VMSC come from ``dtc``."""

    #: Compiled stage-1 surface with the stage-2 thresholds (ev_controllers/data or absolute).
    surface_file: str


@dataclasses.dataclass(frozen=True)
class DtncParams:
    """Neural DTC (see :mod:`.dtnc`); estimator, flux reference and VMSC come from ``dtc``."""

    #: 4-10-10-3 weights (ev_controllers/data or absolute).
    weights_file: str


@dataclasses.dataclass(frozen=True)
class DtcParams:
    """Conventional two-motor DTC with variable master-slave control (see :mod:`.dtc`)."""

    flux_reference_wb: float
    #: Half width of the two-level flux comparator (Wb).
    flux_band_wb: float
    #: Half width of the three-level torque comparators (N m); the paper's is 0.5.
    torque_band_n_m: float
    #: The controller's model of the machine (nameplate and identified values, not the plant's
    #: truth): the T circuit's resistances (ohm) and inductances (H), the pole pairs. The
    #: voltage-model estimator uses r_s_ohm; the blended estimator's current model and the
    #: loss-minimising flux strategy the rest.
    r_s_ohm: float
    r_r_ohm: float
    l_s_h: float
    l_r_h: float
    l_m_h: float
    pole_pairs: int
    #: Corner of the estimator's leaky integrator 1/(s + w_c) (rad/s); 0: pure integrator.
    estimator_leak_rad_per_s: float
    #: Crossover of the blended estimator (rad/s): the voltage model corrected toward the
    #: current model by a PI of gains 2 w_c and w_c^2 (ev_controllers.dtc, step 1), the voltage
    #: model above w_c and the current model below; 0: the voltage model alone (the paper's).
    estimator_crossover_rad_per_s: float
    #: VMSC: the master changes only when the other motor's |torque| is lower by this (N m).
    master_guard_n_m: float
    #: VMSC: and only after the master has held for this long (s).
    master_dwell_s: float
    #: One of MASTER_STRATEGIES: vmsc (the paper's), fixed_front, fixed_rear, mean, max_flux.
    master_strategy: str
    #: The estimator's model of the inverter's on-state drop per device, V0 + r |i| (V, ohm):
    #: what it takes off the applied vector's volt-seconds; 0 and 0: an ideal inverter.
    estimator_device_threshold_v: float
    estimator_device_slope_ohm: float
    #: Below this leg current (A) the modelled threshold drop ramps linearly through zero,
    #: V0 i / i_knee, instead of jumping by 2 V0 at the sign change: the mean drop over a
    #: period whose current ripple crosses zero (ev_controllers.dtc, step 1); 0: the sign model.
    estimator_device_knee_a: float
    #: The inverter's dead time (s) as the estimator models it: each commutation's blanking
    #: volt-seconds, t_d V_dc against the leg's current, added to the flux estimates when the
    #: vector is chosen (ev_controllers.dtc.dead_time_feedforward); 0: none (the paper's).
    estimator_dead_time_s: float
    #: 0: the law acts on the samples of the period it switches in (the paper's ideal); 1: on
    #: those of the period before, a DSP's one-period computation delay
    #: (ev_controllers.dtc.delay_samples).
    sample_delay_periods: int
    #: Each motor's stator current limit (A, the space vector's amplitude, the peak of a phase
    #: current): the torque references limited through the machine model at each motor's
    #: estimated flux, and a vector overridden when it would drive a measured current past
    #: the limit (ev_controllers.dtc, step 6); 0: no limit (the paper's).
    current_limit_a: float
    #: Derating of that torque limit with the measured winding temperature: full torque up to
    #: the start (degC), falling linearly to none over the span (K); span 0: no derating.
    winding_derating_start_degc: float
    winding_derating_span_k: float
    #: And with the inverter's hottest junction (a plant whose junctions follow the losses):
    #: full torque up to the start (degC), none after the span (K); span 0: none.
    junction_derating_start_degc: float
    junction_derating_span_k: float

    def __post_init__(self) -> None:
        require(self.master_strategy in MASTER_STRATEGIES, 'master_strategy',
                f'unknown master strategy {self.master_strategy!r}; '
                f'known: {", ".join(MASTER_STRATEGIES)}')
        _positive(self, 'flux_reference_wb', 'flux_band_wb', 'torque_band_n_m', 'r_s_ohm',
                  'r_r_ohm', 'l_s_h', 'l_r_h', 'l_m_h')
        require(self.pole_pairs >= 1, 'pole_pairs', f'must be >= 1, got {self.pole_pairs}')
        require(self.sample_delay_periods in (0, 1), 'sample_delay_periods',
                f'must be 0 or 1, got {self.sample_delay_periods!r}')
        require(self.l_m_h < min(self.l_s_h, self.l_r_h), 'l_m_h',
                f'must be < l_s_h and l_r_h (leakage must be positive), got {self.l_m_h}')
        for name in ('estimator_leak_rad_per_s', 'estimator_crossover_rad_per_s',
                     'master_guard_n_m', 'master_dwell_s', 'estimator_device_threshold_v',
                     'estimator_device_slope_ohm', 'estimator_device_knee_a',
                     'estimator_dead_time_s', 'current_limit_a', 'winding_derating_span_k',
                     'junction_derating_span_k'):
            value = getattr(self, name)
            require(value >= 0.0 and math.isfinite(value), name, f'must be >= 0, got {value!r}')
        require(math.isfinite(self.winding_derating_start_degc), 'winding_derating_start_degc',
                f'must be finite, got {self.winding_derating_start_degc!r}')
        require(math.isfinite(self.junction_derating_start_degc),
                'junction_derating_start_degc',
                f'must be finite, got {self.junction_derating_start_degc!r}')
        for name in ('winding_derating_span_k', 'junction_derating_span_k'):
            require(getattr(self, name) == 0.0 or self.current_limit_a > 0.0, name,
                    'derating scales the current-limited torque: it needs current_limit_a > 0')

    @property
    def sigma(self) -> float:
        """The machine model's leakage factor 1 - L_m^2 / (L_s L_r)."""
        return 1.0 - self.l_m_h ** 2 / (self.l_s_h * self.l_r_h)


@dataclasses.dataclass(frozen=True)
class FrictionBrakeParams:
    """Series blending of the friction brakes with regeneration, per wheel.

    The speed controller's output may go below -T_max by ``torque_limit_n_m / gear_ratio``
    (motor-shaft equivalent): the motor regenerates up to -T_max and the friction brake takes
    the rest, T_brake,wheel = G max(0, -T_max - u) <= ``torque_limit_n_m``. 0 disables the
    brakes (the paper's drive has none).
    """

    #: The most friction torque one wheel's brake applies (N m at the wheel).
    torque_limit_n_m: float
    #: The controller's model of the motor-to-wheel gear (equal to plant.yaml's).
    gear_ratio: float

    def __post_init__(self) -> None:
        require(self.torque_limit_n_m >= 0.0, 'torque_limit_n_m',
                f'must be >= 0, got {self.torque_limit_n_m!r}')
        _positive(self, 'gear_ratio')

    @property
    def reach_n_m(self) -> float:
        """How far below -T_max the speed controller's output may go (motor-shaft N m)."""
        return self.torque_limit_n_m / self.gear_ratio


@dataclasses.dataclass(frozen=True)
class InverterControllerParams:
    """One inverter's controller: speed loops of its two motors and the switching law."""

    torque_controller: str
    speed_controller: str
    speed_pi: SpeedPiParams
    speed_fl: SpeedFlParams
    speed_ann: SpeedAnnParams
    #: The estimator, flux reference, bands and VMSC of all three torque controllers.
    dtc: DtcParams
    dtfc: DtfcParams
    dtnc: DtncParams
    #: The flux reference's strategy (ev_controllers.flux): rated, or loss-minimising.
    flux: FluxParams
    friction_brake: FrictionBrakeParams
    #: The plug-ins' own parameters by plug-in name (ev_common.plugins: a plug-in's
    #: ``params``), from the files' ``plugins`` section; the run's plug-ins that declare
    #: parameters get their defaults where the files leave them out.
    plugins: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def torque_controller_params(self) -> Any:
        """The torque controller's own parameters (its ``params``), or None."""
        return self.plugins.get(self.torque_controller)

    @property
    def speed_controller_params(self) -> Any:
        """The speed controller's own parameters (its ``params``), or None."""
        return self.plugins.get(self.speed_controller)

    @property
    def speed_torque_limit_n_m(self) -> float:
        """The configured speed controller's torque limit (its plug-in says where it is)."""
        from ev_common.plugins import speed_controller
        return speed_controller(self.speed_controller).torque_limit_n_m(self)

    def __post_init__(self) -> None:
        # any registered controller, the rig's or a plug-in's (ev_common.plugins)
        from ev_common.plugins import speed_controllers, torque_controllers
        for field, known in (('torque_controller', torque_controllers()),
                             ('speed_controller', speed_controllers())):
            name = getattr(self, field)
            require(name in known, field, f'unknown {field.replace("_", " ")} {name!r}; '
                    f'registered: {", ".join(known)}')
        from ev_common.plugins import plugin_sections
        object.__setattr__(self, 'plugins', plugin_sections(
            self.plugins, (self.torque_controller, self.speed_controller)))


@dataclasses.dataclass(frozen=True)
class DifferentialParams:
    """Electronic differential geometry (paper Fig 3): L_w, d_w and the wheel radius R_w."""

    wheelbase_m: float
    track_width_m: float
    wheel_radius_m: float

    def __post_init__(self) -> None:
        _positive(self, 'wheelbase_m', 'track_width_m', 'wheel_radius_m')


def default_controllers_file() -> Path:
    return config_dir() / 'controllers.yaml'


#: Overlays of controllers.yaml per mechanics mode: the speed loops are tuned for the plant
#: they see (a shaft alone, or a wheel that carries a quarter of the car).
MECHANICS_OVERLAYS = {'vehicle': 'controllers_vehicle.yaml'}


def default_controllers_files(mechanics: str) -> str:
    """The rig's layered controller files for a mechanics mode, ``os.pathsep``-separated:
    controllers.yaml, then its overlay for the mode if it has one."""
    files = [default_controllers_file()]
    if mechanics in MECHANICS_OVERLAYS:
        files.append(config_dir() / MECHANICS_OVERLAYS[mechanics])
    return os.pathsep.join(str(f) for f in files)


def load_inverter_controller_params(path: str | Path | None = None,
                                    node_name: str = 'inverter_controller',
                                    **overrides) -> InverterControllerParams:
    """Read :class:`InverterControllerParams`; ``overrides`` replace top-level fields
    (``torque_controller='dtc'``) and are validated like the file."""
    params = load_params(InverterControllerParams,
                         default_controllers_file() if path is None else path, node_name)
    return dataclasses.replace(params, **overrides) if overrides else params


def load_differential_params(path: str | Path | None = None,
                             node_name: str = 'differential') -> DifferentialParams:
    return load_params(DifferentialParams, default_controllers_file() if path is None else path,
                       node_name)

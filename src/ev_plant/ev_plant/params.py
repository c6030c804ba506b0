"""Parameters of the plant: frozen dataclasses with SI units in the field names.

No field has a hidden default: every value comes from a parameter file (the rig's is
``ros2_ws/config/plant.yaml``, which documents where each number comes from). Derived quantities
are properties, computed from the fields, so that they cannot go stale.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ev_common.config import ConfigError, config_dir, load_params, require
from ev_common.topics import WHEEL_NAMES

#: The most breakpoints a magnetising curve may have (the kernel's parameter row holds them).
MAGNETISING_POINTS = 12

MECHANICS_MODES = ('motor_only', 'vehicle')


def _positive(value: float, name: str) -> None:
    require(value > 0.0, name, f'must be > 0, got {value!r}')


@dataclasses.dataclass(frozen=True)
class MotorParams:
    """Squirrel-cage induction motor, T-equivalent circuit referred to the stator.

    Inductances are self inductances: ``l_s_h = L_ls + L_m``, ``l_r_h = L_lr + L_m``.
    """

    r_s_ohm: float
    r_r_ohm: float
    l_s_h: float
    l_r_h: float
    l_m_h: float
    pole_pairs: int
    j_kg_m2: float
    friction_n_m_s_per_rad: float
    rated_torque_n_m: float
    #: Iron loss P_fe = (k_h f + k_e f^2) |psi_s|^2 (W), f the stator frequency (Hz), psi_s the
    #: stator flux linkage (Wb): k_h the hysteresis, k_e the eddy-current coefficient. 0 and 0:
    #: no iron loss (the paper's model).
    iron_hysteresis_w_per_hz_wb2: float
    iron_eddy_w_per_hz2_wb2: float
    #: Magnetising curve of the main path, |psi_m| against |i_m| (peak values, A and Wb), as
    #: breakpoints of a piecewise-linear curve from (0, 0), extended beyond the last point
    #: with its last slope (ev_plant.motor.currents); both empty: the linear l_m_h (the
    #: paper's machine). The leakages l_s_h - l_m_h and l_r_h - l_m_h stay constant.
    magnetising_current_a: tuple[float, ...] = ()
    magnetising_flux_wb: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        self._check_magnetising_curve()
        for name in ('r_s_ohm', 'r_r_ohm', 'l_s_h', 'l_r_h', 'l_m_h', 'j_kg_m2',
                     'rated_torque_n_m'):
            _positive(getattr(self, name), name)
        for name in ('iron_hysteresis_w_per_hz_wb2', 'iron_eddy_w_per_hz2_wb2'):
            value = getattr(self, name)
            require(value >= 0.0 and math.isfinite(value), name, f'must be >= 0, got {value!r}')
        require(self.l_m_h < self.l_s_h, 'l_m_h',
                f'must be < l_s_h (leakage must be positive), got l_m_h={self.l_m_h} '
                f'>= l_s_h={self.l_s_h}')
        require(self.l_m_h < self.l_r_h, 'l_m_h',
                f'must be < l_r_h (leakage must be positive), got l_m_h={self.l_m_h} '
                f'>= l_r_h={self.l_r_h}')
        require(self.pole_pairs >= 1, 'pole_pairs', f'must be >= 1, got {self.pole_pairs}')
        require(self.friction_n_m_s_per_rad >= 0.0, 'friction_n_m_s_per_rad',
                f'must be >= 0, got {self.friction_n_m_s_per_rad}')

    def _check_magnetising_curve(self) -> None:
        i_m, psi_m = self.magnetising_current_a, self.magnetising_flux_wb
        require(len(i_m) == len(psi_m), 'magnetising_flux_wb',
                f'needs one value per magnetising current ({len(i_m)}), got {len(psi_m)}')
        if not i_m:
            return
        require(2 <= len(i_m) <= MAGNETISING_POINTS, 'magnetising_current_a',
                f'needs 2 to {MAGNETISING_POINTS} breakpoints, got {len(i_m)}')
        require(i_m[0] == 0.0 and psi_m[0] == 0.0, 'magnetising_current_a',
                f'the curve must start at (0 A, 0 Wb), got ({i_m[0]}, {psi_m[0]})')
        for name, values in (('magnetising_current_a', i_m), ('magnetising_flux_wb', psi_m)):
            require(all(math.isfinite(v) for v in values) and
                    all(b > a for a, b in zip(values, values[1:])), name,
                    f'must increase strictly (a magnetising curve is monotonic), got '
                    f'{list(values)}')

    @property
    def saturates(self) -> bool:
        """Whether the main inductance follows a magnetising curve (else linear l_m_h)."""
        return bool(self.magnetising_current_a)

    @property
    def sigma(self) -> float:
        """Total leakage factor sigma = 1 - L_m^2 / (L_s L_r)."""
        return 1.0 - self.l_m_h ** 2 / (self.l_s_h * self.l_r_h)

    def iron_loss_w(self, f_hz: float, psi_s_wb: float) -> float:
        """P_fe = (k_h |f| + k_e f^2) psi_s^2 (W): the Steinmetz-type split into hysteresis
        (per cycle, so proportional to f) and eddy-current loss (proportional to f^2), both
        with the square of the flux, as in the loss-segregation models of the drives
        literature; the ev_plant.motor.iron_loss_power the kernel uses."""
        return (self.iron_hysteresis_w_per_hz_wb2 * abs(f_hz)
                + self.iron_eddy_w_per_hz2_wb2 * f_hz * f_hz) * psi_s_wb * psi_s_wb


@dataclasses.dataclass(frozen=True)
class MagicFormulaParams:
    """Pacejka magic formula mu(lambda) = D sin(C atan(B lambda - E (B lambda - atan(B lambda)))).

    Paper eq 19 with C1 = D, C2 = C, C3 = B, C4 = E.
    """

    b: float
    c: float
    d: float
    e: float

    def __post_init__(self) -> None:
        for name in ('b', 'c', 'd'):
            _positive(getattr(self, name), name)
        require(self.e <= 1.0, 'e', f'must be <= 1 for a single-peaked curve, got {self.e}')


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    """Body, wheels and road-load coefficients. Axes: SAE (x forward, y right, z down)."""

    mass_kg: float
    yaw_inertia_kg_m2: float
    wheel_radius_m: float
    wheel_inertia_kg_m2: float
    gear_ratio: float
    frontal_area_m2: float
    drag_coefficient: float
    rolling_resistance_coefficient: float
    air_density_kg_per_m3: float
    wheelbase_m: float
    track_width_m: float
    cg_to_front_axle_m: float
    cg_height_m: float
    cornering_stiffness_front_n_per_rad: float
    cornering_stiffness_rear_n_per_rad: float
    load_transfer_time_constant_s: float
    rolling_resistance_speed_scale_m_per_s: float
    slip_speed_floor_m_per_s: float
    #: The most torque one wheel's friction brake can apply (N m); commands beyond it saturate.
    brake_torque_max_n_m: float
    #: A brake's torque is T smooth_sign(omega / scale): full against the rotation above a few
    #: scales, zero at rest (a smooth stand-in for Coulomb friction that RK4 can integrate).
    brake_speed_scale_rad_per_s: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in ('drag_coefficient', 'rolling_resistance_coefficient'):
                v = getattr(self, f.name)
                require(v >= 0.0, f.name, f'must be >= 0, got {v}')
            else:
                _positive(getattr(self, f.name), f.name)
        require(self.cg_to_front_axle_m < self.wheelbase_m, 'cg_to_front_axle_m',
                f'must be < wheelbase_m={self.wheelbase_m}, got {self.cg_to_front_axle_m}')

    @property
    def cg_to_rear_axle_m(self) -> float:
        """l_r = L - l_f."""
        return self.wheelbase_m - self.cg_to_front_axle_m


@dataclasses.dataclass(frozen=True)
class BatteryParams:
    """The shared DC bus: battery (OCV(SOC) table, series resistance, capacity) and the
    inverters' DC-link capacitor across it."""

    capacity_ah: float
    r_internal_ohm: float
    soc_breakpoints: tuple[float, ...]
    ocv_v: tuple[float, ...]
    soc_initial: float
    #: Both inverters' DC-link capacitance (F): it carries the switching ripple of the DC
    #: current, the battery the mean (time constant R_b C).
    dc_link_capacitance_f: float

    def __post_init__(self) -> None:
        _positive(self.capacity_ah, 'capacity_ah')
        _positive(self.dc_link_capacitance_f, 'dc_link_capacitance_f')
        # > 0: the battery current (OCV - v_C) / R_b is defined by it
        _positive(self.r_internal_ohm, 'r_internal_ohm')
        require(len(self.soc_breakpoints) >= 2, 'soc_breakpoints', 'needs at least 2 points')
        require(len(self.soc_breakpoints) == len(self.ocv_v), 'ocv_v',
                f'needs one value per SOC breakpoint ({len(self.soc_breakpoints)}), '
                f'got {len(self.ocv_v)}')
        require(all(b > a for a, b in zip(self.soc_breakpoints, self.soc_breakpoints[1:])),
                'soc_breakpoints', 'must be strictly increasing')
        require(self.soc_breakpoints[0] >= 0.0 and self.soc_breakpoints[-1] <= 1.0,
                'soc_breakpoints', 'must lie in [0, 1]')
        require(all(v > 0.0 for v in self.ocv_v), 'ocv_v', 'must be > 0')
        require(0.0 <= self.soc_initial <= 1.0, 'soc_initial',
                f'must lie in [0, 1], got {self.soc_initial}')


#: InverterLossParams' hand-valued loss keys (a part's curves replace them).
HAND_LOSS_KEYS = ('igbt_threshold_v', 'igbt_slope_ohm', 'diode_threshold_v', 'diode_slope_ohm',
                  'turn_on_energy_j', 'turn_off_energy_j', 'recovery_energy_j')


@dataclasses.dataclass(frozen=True)
class InverterLossParams:
    """Conduction and switching losses of every device of both inverters (per IGBT and per
    freewheeling diode; all zero: ideal switches, the paper's assumption).

    Conduction (ev_plant.inverter.device_drop): v_CE = V_CE0 + r_CE |i| for a conducting IGBT,
    v_F = V_F0 + r_F |i| for a conducting diode; which one conducts follows from the leg's
    switch state and the sign of its current. Switching, per commutation of a leg, scaled
    linearly in current and DC voltage from the datasheet's reference point (the usual
    first-order scaling): E = E_ref (|i| / I_ref) (V_dc / V_ref), with E_ref = E_on + E_rec when
    the commutation moves the current from a diode to an IGBT and E_off when it moves it from
    an IGBT to a diode.

    Dead time (``dead_time_s``, t_d; 0: ideal complementary switching): after a leg's
    commutation both its gates stay off for t_d, and its pole voltage follows the current's
    direction, the lower diode's rail for i > 0 (out of the leg) and the upper one's for
    i < 0 (ev_plant.inverter.blanked_inverter). It is no loss term: ``lossless`` ignores it.

    ``rated_current_a``: the module's nominal collector current I_C,nom (A), the bound the
    controllers' current limit is checked against (ev_rig.compose.scenario.resolve): the two
    motors of a side share each leg, so their two limits together stay within it.

    ``part``: a datasheet part of the device data (ev_plant.devices, e.g.
    ``Infineon_FF200R12KE3``) instead of the hand values: the drops are its output
    characteristics at ``junction_temperature_degc`` and the switching energies its E_on,
    E_off, E_rr curves, scaled with V_dc / V_test; its nominal current is then the rating
    (``rated_current_a`` must equal it or be left at the part's), and the hand-valued keys
    must stay 0. Empty: the hand values (all 0: ideal switches).
    """

    igbt_threshold_v: float
    igbt_slope_ohm: float
    diode_threshold_v: float
    diode_slope_ohm: float
    turn_on_energy_j: float
    turn_off_energy_j: float
    recovery_energy_j: float
    reference_current_a: float
    reference_voltage_v: float
    dead_time_s: float
    rated_current_a: float
    part: str = ''
    junction_temperature_degc: float = 125.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ('part', 'junction_temperature_degc'):
                continue
            if f.name.startswith('reference_') or f.name == 'rated_current_a':
                _positive(value, f.name)
            else:
                require(value >= 0.0, f.name, f'must be >= 0, got {value!r}')

        require(math.isfinite(self.junction_temperature_degc), 'junction_temperature_degc',
                f'must be finite, got {self.junction_temperature_degc!r}')
        if self.part:
            hand = [n for n in HAND_LOSS_KEYS if getattr(self, n) != 0.0]
            require(not hand, 'part', f'{self.part!r} gives the devices\' curves; the hand '
                    f'values {", ".join(hand)} must then stay 0')
            from ev_plant.devices import load_part
            part = load_part(self.part)
            require(self.rated_current_a == part.i_nom_a, 'rated_current_a',
                    f'{self.part} is rated {part.i_nom_a:g} A; got {self.rated_current_a:g}')

    @property
    def lossless(self) -> bool:
        return not self.part and all(getattr(self, n) == 0.0 for n in HAND_LOSS_KEYS)


@dataclasses.dataclass(frozen=True)
class InverterThermalParams:
    """The inverters' devices' junction temperatures (ev_plant.power_thermal): each device
    (per leg the upper and lower IGBT and diode) its part's Foster network from junction to
    case, the module's case on the inverter's heatsink through the part's case-to-heatsink
    resistance, the heatsink a node of resistance and capacitance to a coolant::

        T_j = T_hs + R_cs P_module + sum_k T_k,   tau_k dT_k/dt = r_k P_device - T_k,
        C_hs dT_hs/dt = P_inverter - (T_hs - T_coolant) / R_hs,

    advanced per control tick with the tick's mean losses, exactly (zero-order hold). With
    ``coupled`` the drops are evaluated at the present T_j of the device that conducts;
    without, every device sits at ``inverter.junction_temperature_degc`` (and the network is
    not advanced). Needs a datasheet part (``inverter.part``) for its Foster networks.
    """

    coupled: bool = False
    coolant_temperature_degc: float = 65.0
    heatsink_to_coolant_k_per_w: float = 0.02
    heatsink_capacitance_j_per_k: float = 2000.0
    #: the junction temperature the analysis counts time above (degC)
    junction_limit_degc: float = 125.0

    def __post_init__(self) -> None:
        for name in ('heatsink_to_coolant_k_per_w', 'heatsink_capacitance_j_per_k'):
            _positive(getattr(self, name), name)
        for name in ('coolant_temperature_degc', 'junction_limit_degc'):
            require(math.isfinite(getattr(self, name)), name,
                    f'must be finite, got {getattr(self, name)!r}')


#: What a trip does to the run (ProtectionParams.on_trip).
TRIP_ACTIONS = ('continue', 'stop')


@dataclasses.dataclass(frozen=True)
class ProtectionParams:
    """The inverters' protection (ev_plant.protection), as a drive's gate driver and control
    board have it; each threshold 0 is off (the default: the paper's plant trips nothing).

    - ``overcurrent_a``: per-leg overcurrent (a desaturation detector's threshold, A, on the
      leg's instantaneous current, both motors' together), checked at the end of every
      integration substep; at most the module's repetitive peak rating 2 I_C,nom
      (2 ``inverter.rated_current_a``), above which it would not protect the module;
    - ``dc_overvoltage_v``: the DC link's voltage (V), checked like the currents; it trips
      both inverters, which share the link;
    - ``junction_limit_degc``: any device junction of an inverter (degC), checked per control
      tick; needs the junctions coupled (``inverter_thermal.coupled``).

    A trip opens all six switches of the inverter, latched for the rest of the run: its motors'
    currents flow through the freewheeling diodes into the DC link until they die out
    (ev_plant.inverter.open_inverter), integrated with ``substeps_when_tripped`` substeps per
    substep. ``on_trip``: ``continue`` (the run goes on with the gates off) or ``stop`` (the
    composed runner ends the run at the end of the vehicle period that tripped; a result, not
    a failure).
    """

    overcurrent_a: float = 0.0
    dc_overvoltage_v: float = 0.0
    junction_limit_degc: float = 0.0
    on_trip: str = 'continue'
    substeps_when_tripped: int = 10

    def __post_init__(self) -> None:
        for name in ('overcurrent_a', 'dc_overvoltage_v', 'junction_limit_degc'):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0.0, name,
                    f'must be >= 0 (0: off), got {value!r}')
        require(self.on_trip in TRIP_ACTIONS, 'on_trip',
                f'must be one of {TRIP_ACTIONS}, got {self.on_trip!r}')
        require(isinstance(self.substeps_when_tripped, int) and self.substeps_when_tripped >= 1,
                'substeps_when_tripped',
                f'must be an integer >= 1, got {self.substeps_when_tripped!r}')

    @property
    def enabled(self) -> bool:
        return self.overcurrent_a > 0.0 or self.dc_overvoltage_v > 0.0 \
            or self.junction_limit_degc > 0.0


@dataclasses.dataclass(frozen=True)
class MotorThermalParams:
    """Each motor's lumped thermal network (ev_plant.motor_thermal): three nodes, the stator
    winding (w), the rotor cage (r) and the frame with the stator core (f), to the ambient (a):

        C_w dT_w/dt = P_cu,s - (T_w - T_f) / R_wf
        C_r dT_r/dt = P_cu,r - (T_r - T_f) / R_rf
        C_f dT_f/dt = P_fe + (T_w - T_f) / R_wf + (T_r - T_f) / R_rf - (T_f - T_a) / R_fa

    fed per control tick by the tick's stator and rotor copper loss and iron loss, every node
    at ``ambient_temperature_degc`` at the start. With ``resistance_feedback`` the plant's
    resistances follow the temperatures every tick, R_s = R_s,ref (1 + alpha_s (T_w - T_ref)),
    R_r = R_r,ref (1 + alpha_r (T_r - T_ref)), R_ref the motor's ``r_s_ohm`` / ``r_r_ohm`` at
    ``reference_temperature_degc``; without it the temperatures are computed and recorded and
    the resistances stay (the paper's machine).
    """

    winding_capacitance_j_per_k: float
    rotor_capacitance_j_per_k: float
    frame_capacitance_j_per_k: float
    winding_to_frame_k_per_w: float
    rotor_to_frame_k_per_w: float
    frame_to_ambient_k_per_w: float
    ambient_temperature_degc: float
    reference_temperature_degc: float
    stator_temperature_coefficient_per_k: float
    rotor_temperature_coefficient_per_k: float
    #: The winding's insulation limit (degC): the analysis reports the time above it.
    winding_limit_degc: float
    resistance_feedback: bool

    def __post_init__(self) -> None:
        for name in ('winding_capacitance_j_per_k', 'rotor_capacitance_j_per_k',
                     'frame_capacitance_j_per_k', 'winding_to_frame_k_per_w',
                     'rotor_to_frame_k_per_w', 'frame_to_ambient_k_per_w'):
            _positive(getattr(self, name), name)
        for name in ('ambient_temperature_degc', 'reference_temperature_degc',
                     'winding_limit_degc'):
            value = getattr(self, name)
            require(math.isfinite(value) and value > -273.15, name,
                    f'must be a temperature above absolute zero (degC), got {value!r}')
        for name in ('stator_temperature_coefficient_per_k',
                     'rotor_temperature_coefficient_per_k'):
            value = getattr(self, name)
            require(math.isfinite(value) and 0.0 <= value < 0.1, name,
                    f'must be in [0, 0.1) per K, got {value!r}')
        require(isinstance(self.resistance_feedback, bool), 'resistance_feedback',
                f'must be true or false, got {self.resistance_feedback!r}')


@dataclasses.dataclass(frozen=True)
class SimParams:
    """Time steps and mechanics mode.

    ``tv_s`` vehicle-control period (the driver and the electronic differential: one new
    reference per period, held by the inverter controllers in between), ``tc_s`` control tick
    (the inverter controllers' speed loops, one kernel call), ``ts_s`` switching period (one
    vector held), ``h_s`` integration substep. ``tv_s / tc_s``, ``tc_s / ts_s`` and
    ``ts_s / h_s`` must be integers.
    """

    tv_s: float
    tc_s: float
    ts_s: float
    h_s: float
    mechanics: str

    def __post_init__(self) -> None:
        for name in ('tv_s', 'tc_s', 'ts_s', 'h_s'):
            _positive(getattr(self, name), name)
        require(self.tc_s <= self.tv_s, 'tc_s',
                f'control tick must not exceed the vehicle period tv_s={self.tv_s}, got '
                f'{self.tc_s}')
        require(self.h_s <= self.ts_s, 'h_s',
                f'substep must not exceed the switching period ts_s={self.ts_s}, got {self.h_s}')
        require(self.ts_s <= self.tc_s, 'ts_s',
                f'switching period must not exceed the tick tc_s={self.tc_s}, got {self.ts_s}')
        for num, den, name, into in ((self.ts_s, self.h_s, 'h_s', 'ts_s'),
                                     (self.tc_s, self.ts_s, 'ts_s', 'tc_s'),
                                     (self.tv_s, self.tc_s, 'tc_s', 'tv_s')):
            ratio = num / den
            require(abs(ratio - round(ratio)) < 1e-9 * ratio, name,
                    f'must divide {into} into an integer number of steps, got ratio {ratio}')
        require(self.mechanics in MECHANICS_MODES, 'mechanics',
                f'must be one of {MECHANICS_MODES}, got {self.mechanics!r}')

    @property
    def substeps_per_period(self) -> int:
        return int(round(self.ts_s / self.h_s))

    @property
    def periods_per_tick(self) -> int:
        return int(round(self.tc_s / self.ts_s))

    @property
    def ticks_per_vehicle_period(self) -> int:
        return int(round(self.tv_s / self.tc_s))


@dataclasses.dataclass(frozen=True)
class MotorOverride:
    """One wheel's departures from the ``motor`` section: any of its keys (None: as ``motor``).

    A hot motor, say: its rotor resistance rises with temperature by ~0.4 %/K (copper) or
    ~0.39 %/K (aluminium cage), so +30 % is a rotor ~75 K above the one it was identified at.
    """

    r_s_ohm: float | None = None
    r_r_ohm: float | None = None
    l_s_h: float | None = None
    l_r_h: float | None = None
    l_m_h: float | None = None
    pole_pairs: int | None = None
    j_kg_m2: float | None = None
    friction_n_m_s_per_rad: float | None = None
    rated_torque_n_m: float | None = None
    magnetising_current_a: tuple[float, ...] | None = None
    magnetising_flux_wb: tuple[float, ...] | None = None

    def changes(self) -> dict:
        """The overridden keys and their values."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None}


@dataclasses.dataclass(frozen=True)
class WheelOverride:
    """One wheel's departures from the shared sections: its motor, its tyre's rolling radius
    (a worn or under-inflated tyre rolls on a smaller radius: ~1-3 %)."""

    motor: MotorOverride = MotorOverride()
    wheel_radius_m: float | None = None

    def __post_init__(self) -> None:
        if self.wheel_radius_m is not None:
            _positive(self.wheel_radius_m, 'wheel_radius_m')


@dataclasses.dataclass(frozen=True)
class WheelOverrides:
    """Per-wheel overrides (section ``wheels``, optional: a wheel without one is as the shared
    sections say). Wheel names fl, fr, rl, rr; an unknown name is an error like any key."""

    fl: WheelOverride = WheelOverride()
    fr: WheelOverride = WheelOverride()
    rl: WheelOverride = WheelOverride()
    rr: WheelOverride = WheelOverride()


@dataclasses.dataclass(frozen=True)
class PlantParams:
    """Everything the plant needs. ``motor`` is every wheel's motor and ``vehicle`` gives every
    wheel's radius unless ``wheels`` overrides them for one wheel (:attr:`motors`,
    :attr:`wheel_radii_m`: the values per wheel, fl fr rl rr)."""

    motor: MotorParams
    tyre: MagicFormulaParams
    vehicle: VehicleParams
    battery: BatteryParams
    sim: SimParams
    inverter: InverterLossParams
    motor_thermal: MotorThermalParams
    inverter_thermal: InverterThermalParams = InverterThermalParams()
    protection: ProtectionParams = ProtectionParams()
    wheels: WheelOverrides = WheelOverrides()

    def __post_init__(self) -> None:
        require(not self.inverter_thermal.coupled or bool(self.inverter.part),
                'inverter_thermal.coupled', 'the junction temperatures need a datasheet part '
                '(inverter.part) for its Foster networks')
        require(self.protection.overcurrent_a <= 2.0 * self.inverter.rated_current_a,
                'protection.overcurrent_a', f'must not exceed the module\'s repetitive peak '
                f'current 2 x inverter.rated_current_a = {2.0 * self.inverter.rated_current_a:g}'
                f' A, got {self.protection.overcurrent_a:g}')
        require(self.protection.junction_limit_degc == 0.0 or self.inverter_thermal.coupled,
                'protection.junction_limit_degc', 'the junction over-temperature protection '
                'needs the junctions coupled to their losses (inverter_thermal.coupled: true, '
                'junction_temperature.plant.yaml)')
        require(self.inverter.dead_time_s < self.sim.ts_s, 'inverter.dead_time_s',
                f'must be shorter than the switching period sim.ts_s = {self.sim.ts_s!r} s, '
                f'got {self.inverter.dead_time_s!r}')
        for name in WHEEL_NAMES:
            changes = getattr(self.wheels, name).motor.changes()
            try:
                motor = dataclasses.replace(self.motor, **changes)
            except ConfigError as exc:
                raise ConfigError(f'wheels.{name}.motor: {exc}') from None
            object.__setattr__(self, f'_motor_{name}', motor)

    @property
    def motors(self) -> tuple[MotorParams, MotorParams, MotorParams, MotorParams]:
        """Each wheel's motor (fl fr rl rr): ``motor`` with the wheel's overrides, validated."""
        return tuple(getattr(self, f'_motor_{w}') for w in WHEEL_NAMES)

    @property
    def wheel_radii_m(self) -> tuple[float, float, float, float]:
        """Each wheel's rolling radius (m): ``vehicle.wheel_radius_m`` unless overridden."""
        return tuple(getattr(self.wheels, w).wheel_radius_m or self.vehicle.wheel_radius_m
                     for w in WHEEL_NAMES)

    @property
    def equal_wheels(self) -> bool:
        """True when no wheel overrides anything (the paper's four identical drives)."""
        return self.wheels == WheelOverrides()

    def with_sim(self, **fields) -> 'PlantParams':
        """Copy with ``sim`` fields changed and validated: ``p.with_sim(mechanics='vehicle')``."""
        return dataclasses.replace(self, sim=dataclasses.replace(self.sim, **fields))


def default_plant_params_file() -> Path:
    return config_dir() / 'plant.yaml'


def load_plant_params(path: str | Path | None = None, node_name: str = 'plant') -> PlantParams:
    """Read :class:`PlantParams` from a ROS 2 params file (default: ros2_ws/config/plant.yaml)."""
    return load_params(PlantParams, default_plant_params_file() if path is None else path,
                       node_name)


GRAVITY_M_PER_S2 = 9.81

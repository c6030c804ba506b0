"""A scenario: what to drive, with which mechanics and controllers, from which parameter files.

Everything a run depends on is in a :class:`Scenario` and the parameter files it names, and all
of it is stored in the run's bag (MCAP metadata), so a bag describes the run that made it.

A scenario can be a file (:func:`load_scenario`; the rig's are in ros2_ws/config/scenarios/):
YAML with the fields of :class:`Scenario` (every one optional, unknown keys are errors) and
``plant_overlays``, parameter files layered on the plant file (paths relative to the scenario
file), e.g. one motor's rotor resistance::

    name: hot_rl_motor
    description: rotor resistance +30 % on rl
    route: paper_route
    mechanics: motor_only
    plant_overlays: [hot_rl_motor.plant.yaml]
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import yaml

from ev_common.config import (
    CONTROLLER_FILE_NODES,
    PLANT_FILE_NODES,
    ConfigError,
    check_sections,
    config_dir,
    from_mapping,
    read_yaml_mapping,
    to_mapping,
)
from ev_common.topics import CONTRACT_VERSION
from ev_controllers.params import (
    DifferentialParams,
    InverterControllerParams,
    default_controllers_files,
    load_differential_params,
    load_inverter_controller_params,
)
from ev_driver.profiles import Route, SpeedTrace, load_profile
from ev_plant.params import PlantParams, default_plant_params_file, load_plant_params


@dataclasses.dataclass(frozen=True)
class Scenario:
    """``route``: a shipped route or cycle name (paper_route, wltc_class3b, ...) or a file.
    ``duration_s`` None: the whole profile. ``plant_params_file`` None: the rig's
    ros2_ws/config/plant.yaml. ``controllers_file`` None: the rig's controllers.yaml with its
    overlay for the mechanics mode (controllers_vehicle.yaml in vehicle mode); several files
    separated by ``os.pathsep`` are layered, later ones overriding; ``controller_overlays``:
    files layered over those (the given ones or the defaults). ``mechanics``,
    ``torque_controller``, ``speed_controller``, ``master_strategy`` None: as in those
    files. ``name``: the scenario's name (its bag's default name starts with it)."""

    route: str = 'paper_route'
    mechanics: str | None = None
    torque_controller: str | None = None
    speed_controller: str | None = None
    master_strategy: str | None = None
    duration_s: float | None = None
    plant_params_file: str | None = None
    controllers_file: str | None = None
    controller_overlays: str | None = None
    #: What of /plant/samples (the per-switching-period samples) the bag keeps: RECORDING.
    recording: str = 'auto'
    #: [start, end) windows (s) of the ``windows`` profile; empty: DEFAULT_WINDOWS.
    sample_windows_s: tuple[tuple[float, float], ...] = ()
    name: str = ''
    description: str = ''

    def replace(self, **fields) -> 'Scenario':
        """Copy with the given fields changed; a None value keeps the field (command-line
        options that were not given)."""
        return dataclasses.replace(self, **{k: v for k, v in fields.items() if v is not None})

    def with_plant_overlay(self, files: str | None) -> 'Scenario':
        """Copy with the plant parameter ``files`` (``os.pathsep``-separated) layered over
        the ones in force (this scenario's, or plant.yaml); None or empty: unchanged."""
        if not files:
            return self
        return dataclasses.replace(self, plant_params_file=os.pathsep.join(
            [self.plant_params_file or str(default_plant_params_file()), files]))


#: Where the rig's scenario files are.
def scenarios_dir() -> Path:
    return config_dir() / 'scenarios'


def available_scenarios() -> list[str]:
    return sorted(p.stem for p in scenarios_dir().glob('*.yaml')
                  if not p.name.endswith('.plant.yaml'))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A :class:`Scenario` from a scenario file, by path or by the name of a shipped one
    (``hot_rl_motor``); errors name the file and the key."""
    path = Path(name_or_path)
    if not path.suffix:
        path = scenarios_dir() / f'{path.name}.yaml'
        if not path.is_file():
            raise ConfigError(f'unknown scenario {str(name_or_path)!r}; shipped: '
                              f'{", ".join(available_scenarios())} (or give a .yaml path)')
    if not path.is_file():
        raise ConfigError(f'scenario file not found: {path}')
    doc = read_yaml_mapping(path, 'scenario fields')
    overlays = doc.pop('plant_overlays', [])
    if not isinstance(overlays, list) or not all(isinstance(o, str) for o in overlays):
        raise ConfigError(f'{path}: plant_overlays: expected a list of parameter files')
    here = path.parent
    files = [str(here / o) for o in overlays]
    for f in files:
        if not Path(f).is_file():
            raise ConfigError(f'{path}: plant_overlays: file not found: {f}')
    if files:
        base = doc.get('plant_params_file') or str(default_plant_params_file())
        doc['plant_params_file'] = os.pathsep.join([base, *files])
    route = doc.get('route')
    if isinstance(route, str) and Path(route).suffix and not Path(route).is_absolute():
        doc['route'] = str(here / route)
    doc.setdefault('name', path.stem)
    try:
        return from_mapping(Scenario, doc)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None


#: Recording profiles: which ticks' /plant/samples go into the bag (every other topic is
#: recorded every tick in every profile, so the lockstep record stays complete).
RECORDING = {
    'full': 'per-switching-period samples every tick (~2.5 MB per simulated second)',
    'windows': 'samples only of the vehicle periods with a tick that starts inside '
               'sample_windows_s',
    'ticks': 'no per-switching-period samples: tick-rate topics only',
    'auto': f'full for runs up to {120:d} s, windows beyond',
}
AUTO_FULL_MAX_S = 120.0
#: The windows profile's default: 1 s every 60 s, starting at 30 s (3 % of the samples).
DEFAULT_WINDOW_PERIOD_S = 60.0
DEFAULT_WINDOW_S = 1.0


@dataclasses.dataclass(frozen=True)
class ResolvedScenario:
    """A scenario with its files read and its overrides applied (validated)."""

    scenario: Scenario
    profile: Route | SpeedTrace
    plant: PlantParams
    controller: InverterControllerParams
    differential: DifferentialParams
    duration_s: float
    #: The controller parameter files the run read, layered (``os.pathsep``-separated).
    controllers_files: str
    #: The recording profile in force (never 'auto') and its sample windows (s).
    recording: str
    sample_windows_s: tuple[tuple[float, float], ...]

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration_s / self.plant.sim.tc_s))

    @property
    def n_vehicle_periods(self) -> int:
        return int(round(self.duration_s / self.plant.sim.tv_s))

    def metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records: the scenario and every parameter set, as YAML text."""
        def dump(obj) -> dict[str, str]:
            return {'yaml': yaml.safe_dump(to_mapping(obj), sort_keys=False)}
        profile = to_mapping(self.profile) if isinstance(self.profile, Route) else {
            'name': self.profile.name, 'samples': len(self.profile.time_s)}
        return {
            'rig.scenario': {'yaml': yaml.safe_dump({
                **dataclasses.asdict(self.scenario), 'duration_s': self.duration_s,
                'controllers_files': self.controllers_files.split(os.pathsep),
                'recording_in_force': self.recording,
                'sample_windows_in_force_s': [list(w) for w in self.sample_windows_s],
                'profile': profile}, sort_keys=False)},
            'rig.contract': {'yaml': yaml.safe_dump({'version': CONTRACT_VERSION})},
            'rig.plant': dump(self.plant),
            'rig.inverter_controller': dump(self.controller),
            'rig.differential': dump(self.differential),
            **self._devices_metadata(),
        }

    def _devices_metadata(self) -> dict[str, dict[str, str]]:
        """``rig.devices``: the inverter's datasheet part, the data's version, the curves
        used and where the plant leaves them (ev_plant.devices); none with hand values."""
        inv = self.plant.inverter
        if not inv.part:
            return {}
        from ev_plant.devices import extrapolations, load_part
        part = load_part(inv.part)
        return {'rig.devices': {'yaml': yaml.safe_dump({
            **part.summary(), 'junction_temperature_degc': inv.junction_temperature_degc,
            'extrapolated': extrapolations(part, inv.junction_temperature_degc,
                                           4.0 * part.i_nom_a)}, sort_keys=False)}}


def check_current_limit(plant: PlantParams, controller: InverterControllerParams,
                        controllers_files: str) -> None:
    """The controllers' current limit within the inverter's module: the two motors of a side
    share each leg, so 2 ``dtc.current_limit_a`` <= ``inverter.rated_current_a``."""
    if controller.dtc.junction_derating_span_k > 0.0 and not plant.inverter_thermal.coupled:
        raise ConfigError(
            f'{controllers_files}: dtc.junction_derating_span_k derates with the inverter\'s '
            'junction temperature, but the plant\'s junctions do not follow the losses '
            '(inverter_thermal.coupled is false: they sit at inverter.junction_temperature_degc);'
            ' layer ros2_ws/config/junction_temperature.plant.yaml')
    limit = controller.dtc.current_limit_a
    rated = plant.inverter.rated_current_a
    if 2.0 * limit > rated:
        raise ConfigError(
            f'{controllers_files}: dtc.current_limit_a {limit:g} A is above the module\'s '
            f'rating: the two motors of a side share each inverter leg, so their limits '
            f'({2.0 * limit:g} A) exceed inverter.rated_current_a {rated:g} A of the plant '
            'parameters; at most rated_current_a / 2')


def build_controllers(controller, ts_s: float, tc_s: float) -> None:
    """Build the run's switching law and speed loop once, as each inverter controller will:
    so that what a plug-in's ``make`` checks of its parameters is a named error before
    anything runs (the launcher starts no node), not a controller node that exits mid-start."""
    from ev_common.plugins import speed_controller, torque_controller
    for what, name, build in (
            ('torque controller', controller.torque_controller,
             lambda: torque_controller(controller.torque_controller).make(controller, ts_s,
                                                                          None)),
            ('speed controller', controller.speed_controller,
             lambda: speed_controller(controller.speed_controller).make(controller, tc_s))):
        try:
            build()
        except ConfigError:
            raise
        except Exception as exc:    # a plug-in's own check: named, not a traceback
            raise ConfigError(f'{what} {name!r} refuses its parameters: '
                              f'{type(exc).__name__}: {exc}') from None


def resolve(s: Scenario) -> ResolvedScenario:
    """Read and validate everything; errors name the file and key."""
    profile = load_profile(s.route)
    if s.plant_params_file:
        check_sections(s.plant_params_file, PLANT_FILE_NODES, 'plant parameters')
    plant = load_plant_params(s.plant_params_file)
    if s.mechanics is not None:
        plant = plant.with_sim(mechanics=s.mechanics)
    overrides = {k: v for k, v in (('torque_controller', s.torque_controller),
                                   ('speed_controller', s.speed_controller)) if v is not None}
    files = s.controllers_file or default_controllers_files(plant.sim.mechanics)
    if s.controller_overlays:
        files = os.pathsep.join([files, s.controller_overlays])
    check_sections(files, CONTROLLER_FILE_NODES, 'controller parameters')
    controller = load_inverter_controller_params(files, **overrides)
    if s.master_strategy is not None:
        controller = dataclasses.replace(controller, dtc=dataclasses.replace(
            controller.dtc, master_strategy=s.master_strategy))
    differential = load_differential_params(files)
    check_current_limit(plant, controller, files)
    build_controllers(controller, plant.sim.ts_s, plant.sim.tc_s)
    duration = profile.duration_s if s.duration_s is None else float(s.duration_s)
    if not 0.0 < duration < math.inf:
        raise ValueError(f'duration_s must be > 0 and finite, got {s.duration_s!r}')
    periods = duration / plant.sim.tv_s
    if abs(periods - round(periods)) > 1e-9 * max(1.0, periods):
        raise ValueError(f'duration_s {duration:g} s is not a whole number of vehicle periods '
                         f'(sim.tv_s = {plant.sim.tv_s:g} s): the vehicle-rate topics would end '
                         'mid-period; choose a multiple')
    recording, windows = _recording(s, duration)
    return ResolvedScenario(s, profile, plant, controller, differential, duration, files,
                            recording, windows)


def _recording(s: Scenario, duration_s: float) -> tuple[str, tuple[tuple[float, float], ...]]:
    if s.recording not in RECORDING:
        raise ValueError(f'recording must be one of {", ".join(RECORDING)}, got '
                         f'{s.recording!r}')
    profile = s.recording
    if profile == 'auto':
        profile = 'full' if duration_s <= AUTO_FULL_MAX_S else 'windows'
    if profile != 'windows':
        if s.sample_windows_s and s.recording != 'auto':
            raise ValueError(f'sample_windows_s is only for recording windows, not {profile!r}')
        return profile, ()
    windows = tuple((float(a), float(b)) for a, b in s.sample_windows_s)
    for a, b in windows:
        if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b):
            raise ValueError(f'sample window [{a}, {b}) s: need 0 <= start < end')
    if not windows:
        starts = np.arange(DEFAULT_WINDOW_PERIOD_S / 2, duration_s, DEFAULT_WINDOW_PERIOD_S)
        windows = tuple((float(a), float(min(a + DEFAULT_WINDOW_S, duration_s)))
                        for a in starts)
    return 'windows', windows


def parse_window(text: str) -> tuple[float, float]:
    """``START:END`` (s) of a command line's sample window."""
    try:
        a, b = (float(x) for x in text.split(':'))
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected START:END in seconds, got {text!r}') from None
    return a, b


def sample_ticks(r: ResolvedScenario) -> np.ndarray:
    """Per tick: whether its /plant/samples message is recorded (the recording profile)."""
    n = r.n_ticks
    if r.recording == 'full':
        return np.ones(n, dtype=bool)
    keep = np.zeros(n, dtype=bool)
    tc = r.plant.sim.tc_s
    for a, b in r.sample_windows_s:
        keep[int(math.ceil(a / tc - 1e-9)):int(math.ceil(b / tc - 1e-9))] = True
    return keep


def sample_blocks(r: ResolvedScenario) -> np.ndarray:
    """Per vehicle period: whether its /plant/samples message (the period's ticks' switching
    periods) is recorded: when any of its ticks is (:func:`sample_ticks`)."""
    return sample_ticks(r).reshape(r.n_vehicle_periods, -1).any(axis=1)


def default_bag_path(r: ResolvedScenario, root: Path) -> Path:
    """``<root>/<route>_<mechanics>_<torque>_<speed>.mcap``; a named scenario's bag is
    ``<root>/<scenario>_<torque>_<speed>_<master strategy>.mcap``."""
    c = r.controller
    if r.scenario.name:
        return root / (f'{r.scenario.name}_{c.torque_controller}_{c.speed_controller}_'
                       f'{c.dtc.master_strategy}.mcap')
    return root / (f'{Path(r.scenario.route).stem}_{r.plant.sim.mechanics}_'
                   f'{c.torque_controller}_{c.speed_controller}.mcap')

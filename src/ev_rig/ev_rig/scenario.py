"""A scenario: what to drive, with which mechanics and controllers, from which parameter files.

Everything a run depends on is in a :class:`Scenario` and the parameter files it names, and all
of it is stored in the run's bag (MCAP metadata), so a bag describes the run that made it.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml

from ev_common.config import to_mapping
from ev_controllers.params import (
    DifferentialParams,
    InverterControllerParams,
    load_differential_params,
    load_inverter_controller_params,
)
from ev_driver.profiles import Route, SpeedTrace, load_profile
from ev_plant.params import PlantParams, load_plant_params


@dataclasses.dataclass(frozen=True)
class Scenario:
    """``route``: a shipped route or cycle name (paper_route, wltc_class3b, ...) or a file.
    ``duration_s`` None: the whole profile. ``plant_params_file`` / ``controllers_file`` None:
    the rig's ros2_ws/config files. ``mechanics``, ``torque_controller``, ``speed_controller``
    None: as in those files."""

    route: str = 'paper_route'
    mechanics: str | None = None
    torque_controller: str | None = None
    speed_controller: str | None = None
    duration_s: float | None = None
    plant_params_file: str | None = None
    controllers_file: str | None = None


@dataclasses.dataclass(frozen=True)
class ResolvedScenario:
    """A scenario with its files read and its overrides applied (validated)."""

    scenario: Scenario
    profile: Route | SpeedTrace
    plant: PlantParams
    controller: InverterControllerParams
    differential: DifferentialParams
    duration_s: float

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration_s / self.plant.sim.tc_s))

    def metadata(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records: the scenario and every parameter set, as YAML text."""
        def dump(obj) -> dict[str, str]:
            return {'yaml': yaml.safe_dump(to_mapping(obj), sort_keys=False)}
        profile = to_mapping(self.profile) if isinstance(self.profile, Route) else {
            'name': self.profile.name, 'samples': len(self.profile.time_s)}
        return {
            'rig.scenario': {'yaml': yaml.safe_dump({
                **dataclasses.asdict(self.scenario), 'duration_s': self.duration_s,
                'profile': profile}, sort_keys=False)},
            'rig.plant': dump(self.plant),
            'rig.inverter_controller': dump(self.controller),
            'rig.differential': dump(self.differential),
        }


def resolve(s: Scenario) -> ResolvedScenario:
    """Read and validate everything; errors name the file and key."""
    profile = load_profile(s.route)
    plant = load_plant_params(s.plant_params_file)
    if s.mechanics is not None:
        plant = plant.with_sim(mechanics=s.mechanics)
    overrides = {k: v for k, v in (('torque_controller', s.torque_controller),
                                   ('speed_controller', s.speed_controller)) if v is not None}
    controller = load_inverter_controller_params(s.controllers_file, **overrides)
    differential = load_differential_params(s.controllers_file)
    duration = profile.duration_s if s.duration_s is None else float(s.duration_s)
    if not duration > 0.0:
        raise ValueError(f'duration_s must be > 0, got {s.duration_s!r}')
    return ResolvedScenario(s, profile, plant, controller, differential, duration)


def default_bag_path(r: ResolvedScenario, root: Path) -> Path:
    """``<root>/<route>_<mechanics>_<torque>_<speed>.mcap``."""
    return root / (f'{Path(r.scenario.route).stem}_{r.plant.sim.mechanics}_'
                   f'{r.controller.torque_controller}_{r.controller.speed_controller}.mcap')

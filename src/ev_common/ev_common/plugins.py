"""The registry of controllers: torque controllers (switching laws) and speed controllers, found
through Python entry points, so that a user's controller needs no edit of the rig.

Two entry-point groups; each entry's name is the controller's name (what ``torque_controller``
and ``speed_controller`` in the controllers file select) and its object is one of the
dataclasses below::

    [project.entry-points."ev_rig.torque_controllers"]
    my_law = "my_package.law:PLUGIN"          # a TorqueControllerPlugin
    [project.entry-points."ev_rig.speed_controllers"]
    my_pi = "my_package.speed:PLUGIN"         # a SpeedControllerPlugin

A plug-in may declare its own parameters (``params``: a frozen dataclass, every field with a
default, a ``description`` in each field's metadata, limits checked in ``__post_init__`` with
ev_common.config.require); it reads them from its section of the controllers file,
``plugins: {<its name>: {...}}``, checked like every parameter (:func:`plugin_sections`).

The rig's own DTC, DTFC and DTNC, and PI, FL and ANN, register the same way (ev_controllers'
setup.py). The plant hosts whichever law a command names by looking it up here (it does not
import the package that defines it), and the inverter controllers build theirs from here.
docs/plugins.md says how to write one.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib.util
import os
import sys
from collections.abc import Mapping
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Callable

from ev_common.config import ConfigError, from_mapping

TORQUE_GROUP = 'ev_rig.torque_controllers'
SPEED_GROUP = 'ev_rig.speed_controllers'
#: The first parameters of every law, which the inverter controller writes each tick: the
#: torque references of the side's front and rear motor, and the stator flux reference.
LAW_REFERENCE_NAMES = ('torque_reference_n_m_front', 'torque_reference_n_m_rear',
                       'flux_reference_wb')


@dataclasses.dataclass(frozen=True)
class TorqueControllerPlugin:
    """A switching law the rig can run (the contract of ev_common.switching).

    ``param_names``: the law's parameter vector, which the inverter controller sends every
    tick (its command's channels); it starts with :data:`LAW_REFERENCE_NAMES`.
    ``state_names``: the law's state vector (the ``<side>_<name>`` columns of /plant/state).
    ``make(params, ts_s, master_mode)``: a fresh ``SwitchingLaw`` from the controllers file's
    parameters (an ``ev_controllers.params.InverterControllerParams``: the motor model, bands
    and flux reference of its ``dtc`` section are every law's) at switching period ``ts_s``.
    ``load_params(controllers_files, name)``: those parameters from the files (how the plant,
    which hosts the law in tick mode, gets them without importing the package).
    ``params``: the plug-in's own parameters (module docstring), or None.
    ``switching_only``: the law is not compiled (a Python callable, such as an FMU's), so the
    plant's kernel cannot host it: it runs only in the controller nodes, in switching
    exchange mode (:func:`require_hostable`).
    """

    param_names: tuple[str, ...]
    state_names: tuple[str, ...]
    make: Callable[[Any, float, int | None], Any]
    load_params: Callable[[str | None, str], Any]
    params: type | None = None
    switching_only: bool = False

    def host(self, name: str, controllers_files: str | None, ts_s: float) -> Any:
        """The law as the plant hosts it: from the controllers files the run uses."""
        return self.make(self.load_params(controllers_files, name), ts_s, None)


def require_hostable(name: str, exchange: str) -> None:
    """A ConfigError if torque controller ``name`` cannot run in ``exchange`` mode: a
    switching-only law (:class:`TorqueControllerPlugin`) in tick mode, which the composed
    runner always is."""
    if exchange == 'tick' and torque_controller(name).switching_only:
        raise ConfigError(f'torque controller {name!r} runs only in the controller nodes (it is '
                          'not compiled, so the plant cannot host it): run it through the graph '
                          'with --exchange switching')


@dataclasses.dataclass(frozen=True)
class SpeedControllerPlugin:
    """A speed controller: ``make(params, tc_s)`` returns an object whose
    ``step(omega_ref_rad_per_s, omega_rad_per_s)`` gives the torque reference (N m at the motor
    shaft) once per control tick ``tc_s``; ``params`` as for :class:`TorqueControllerPlugin`.
    ``torque_limit_n_m(params)``: the most torque it asks for (the brakes take the rest).
    ``params``: its own parameters (module docstring), or None."""

    make: Callable[[Any, float], Any]
    torque_limit_n_m: Callable[[Any], float]
    params: type | None = None


class ControllerFault(RuntimeError):
    """A controller failed during the run (an FMU's doStep, a plug-in's own check): the run
    stops with this error, as it does for a plant fault (the node exits 3; the composed
    runner ends the bag marked incomplete)."""


#: The rig's own packages: scripts/env.sh keys the numba cache folder on their sources.
RIG_PACKAGES = ('ev_common', 'ev_controllers', 'ev_driver', 'ev_plant', 'ev_rig')


@contextlib.contextmanager
def _cache_keyed_on_sources(ep):
    """While a plug-in's module is imported, numba caches what it compiles in a folder keyed on
    the plug-in package's sources: numba checks only the file that defines a cached function,
    not those of the functions it calls, so a cached law whose helper module was edited would
    otherwise keep the old helper. Within the run's cache folder (NUMBA_CACHE_DIR, as
    scripts/env.sh sets it; without one numba's default stands)."""
    import numba
    base = numba.config.CACHE_DIR
    top = ep.value.split(':')[0].split('.')[0]
    spec = importlib.util.find_spec(top) if base and top not in RIG_PACKAGES else None
    if spec is None:
        yield
        return
    if spec.submodule_search_locations:     # a package: every module in it
        files = [(Path(root), f) for root in spec.submodule_search_locations
                 for f in sorted(Path(root).rglob('*.py'))]
    else:                                   # a lone module
        files = [(Path(spec.origin).parent, Path(spec.origin))]
    digest = hashlib.sha256()
    for root, f in files:
        digest.update(str(f.relative_to(root)).encode() + b'\0' + f.read_bytes() + b'\0')
    numba.config.CACHE_DIR = os.path.join(base, 'plugins', f'{top}-{digest.hexdigest()[:16]}')
    try:
        yield
    finally:
        numba.config.CACHE_DIR = base


@functools.lru_cache(maxsize=None)
def _load_all(group: str) -> tuple[dict[str, Any], dict[str, str]]:
    """The group's plug-ins by name, and the broken ones by name with why: a plug-in that
    cannot be loaded, or is not what its group takes, is reported once per process (a warning
    on stderr naming it and why) and breaks only the runs that name it."""
    want = TorqueControllerPlugin if group == TORQUE_GROUP else SpeedControllerPlugin
    out, broken = {}, {}
    for ep in sorted(entry_points(group=group), key=lambda e: e.name):
        where = f'entry point {ep.name!r} = {ep.value!r} of group {group}'
        try:
            with _cache_keyed_on_sources(ep):
                obj = ep.load()
        except Exception as exc:        # a broken plug-in is named, not a traceback
            broken[ep.name] = f'{where}: cannot be loaded: {type(exc).__name__}: {exc}'
            continue
        if not isinstance(obj, want):
            broken[ep.name] = f'{where}: is a {type(obj).__name__}, not a {want.__name__}'
        elif want is TorqueControllerPlugin and \
                tuple(obj.param_names[:3]) != LAW_REFERENCE_NAMES:
            broken[ep.name] = (f'{where}: its parameters must start with '
                               f'{LAW_REFERENCE_NAMES}, got {tuple(obj.param_names[:3])}')
        elif obj.params is not None and (why := _params_problem(obj.params)):
            broken[ep.name] = f'{where}: its params {why}'
        else:
            out[ep.name] = obj
    for why in broken.values():
        print(f'warning: {why} (only the runs that use it fail)', file=sys.stderr)
    return out, broken


def _load(group: str) -> dict[str, Any]:
    return _load_all(group)[0]


def torque_controllers() -> dict[str, TorqueControllerPlugin]:
    """Every registered torque controller that loads, by name."""
    return _load(TORQUE_GROUP)


def speed_controllers() -> dict[str, SpeedControllerPlugin]:
    """Every registered speed controller that loads, by name."""
    return _load(SPEED_GROUP)


def _lookup(group: str, what: str, name: str):
    known, broken = _load_all(group)
    if name in broken:
        raise ConfigError(broken[name])
    if name not in known:
        raise ConfigError(f'unknown {what} {name!r}; registered: '
                          f'{", ".join(known) or "none"} (entry points of {group})')
    return known[name]


def torque_controller(name: str) -> TorqueControllerPlugin:
    return _lookup(TORQUE_GROUP, 'torque controller', name)


def speed_controller(name: str) -> SpeedControllerPlugin:
    return _lookup(SPEED_GROUP, 'speed controller', name)


def _params_problem(cls) -> str:
    """Why ``cls`` cannot be a plug-in's parameters ('' if it can): a frozen dataclass whose
    every field has a default and a description."""
    if not (dataclasses.is_dataclass(cls) and isinstance(cls, type)
            and cls.__dataclass_params__.frozen):
        return f'{cls!r} is not a frozen dataclass'
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            return f'field {f.name!r} has no default'
        if not f.metadata.get('description'):
            return f'field {f.name!r} has no description (metadata={{"description": ...}})'
    return ''


def _declaring(name: str) -> list[Any]:
    """The plug-ins called ``name`` (either group) that declare parameters."""
    return [obj for group in (TORQUE_GROUP, SPEED_GROUP)
            for n, obj in _load_all(group)[0].items() if n == name and obj.params is not None]


def _with_params(name: str) -> Any:
    """The plug-in ``name`` (either group) that declares parameters, or a ConfigError."""
    found = _declaring(name)
    if len(found) == 1:
        return found[0]
    registered = {n for group in (TORQUE_GROUP, SPEED_GROUP) for n in _load_all(group)[0]}
    if name not in registered:
        raise ConfigError(f'plugins.{name}: no plug-in of that name is registered; '
                          f'registered: {", ".join(sorted(registered))}')
    if not found:
        raise ConfigError(f'plugins.{name}: the plug-in {name!r} declares no parameters')
    raise ConfigError(f'plugins.{name}: a torque and a speed controller of that name both '
                      'declare parameters; rename one of them')


def plugin_sections(sections: dict, in_use: tuple[str, ...]) -> dict:
    """The controllers file's ``plugins`` section checked: each entry's plug-in is registered
    and declares parameters, its values are read strictly into them (ev_common.config:
    unknown key, type and limits named, under ``plugins.<name>``); the plug-ins ``in_use`` that
    declare parameters get their defaults where the files leave them out. Returns name ->
    the parameters (instances of each plug-in's ``params``)."""
    out = {}
    for name, section in sections.items():
        cls = _with_params(name).params
        if isinstance(section, cls):
            out[name] = section
            continue
        if section is not None and not isinstance(section, Mapping):
            raise ConfigError(f'plugins.{name}: expected a mapping of its parameters, '
                              f'got {section!r}')
        out[name] = from_mapping(cls, section or {}, f'plugins.{name}')
    for name in in_use:
        if name not in out and (found := _declaring(name)):
            out[name] = from_mapping(found[0].params, {}, f'plugins.{name}')
    return out


def _describe_params(cls) -> list[str]:
    """One line per field: its default (the field's own: a plug-in may refuse its defaults,
    to make a user give a value) and its description."""
    return [f'      {f.name} = '
            f'{(f.default if f.default_factory is dataclasses.MISSING else f.default_factory())!r}'
            f': {f.metadata["description"]}' for f in dataclasses.fields(cls)]


def describe() -> str:
    """The installed plug-ins, as ``python -m ev_common.plugins`` prints them: each torque
    controller with its law's parameters and state, each speed controller, and the broken
    ones with why."""
    lines = []
    for group, what in ((TORQUE_GROUP, 'torque controllers'), (SPEED_GROUP, 'speed controllers')):
        known, broken = _load_all(group)
        lines.append(f'{what} (entry points of {group}):')
        for name, obj in known.items():
            extra = ''
            if isinstance(obj, TorqueControllerPlugin):
                extra = (f': parameters {", ".join(obj.param_names)}; '
                         f'{len(obj.state_names)} state values')
            lines.append(f'  {name}{extra}')
            if obj.params is not None:
                lines.append(f'    its parameters (plugins.{name} in the controllers file):')
                lines += _describe_params(obj.params)
        lines += [f'  {name}: BROKEN: {why}' for name, why in broken.items()]
    return '\n'.join(lines)


if __name__ == '__main__':
    # the imported module, not this __main__ copy: the entry points' objects are its classes'
    from ev_common import plugins as _installed
    print(_installed.describe())

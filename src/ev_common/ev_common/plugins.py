"""The registry of controllers: torque controllers (switching laws) and speed controllers, found
through Python entry points, so that a user's controller needs no edit of the rig.

Two entry-point groups; each entry's name is the controller's name (what ``torque_controller``
and ``speed_controller`` in the controllers file select) and its object is one of the
dataclasses below::

    [project.entry-points."ev_rig.torque_controllers"]
    my_law = "my_package.law:PLUGIN"          # a TorqueControllerPlugin
    [project.entry-points."ev_rig.speed_controllers"]
    my_pi = "my_package.speed:PLUGIN"         # a SpeedControllerPlugin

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
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, Callable

from ev_common.config import ConfigError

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
    """

    param_names: tuple[str, ...]
    state_names: tuple[str, ...]
    make: Callable[[Any, float, int | None], Any]
    load_params: Callable[[str | None, str], Any]

    def host(self, name: str, controllers_files: str | None, ts_s: float) -> Any:
        """The law as the plant hosts it: from the controllers files the run uses."""
        return self.make(self.load_params(controllers_files, name), ts_s, None)


@dataclasses.dataclass(frozen=True)
class SpeedControllerPlugin:
    """A speed controller: ``make(params, tc_s)`` returns an object whose
    ``step(omega_ref_rad_per_s, omega_rad_per_s)`` gives the torque reference (N m at the motor
    shaft) once per control tick ``tc_s``; ``params`` as for :class:`TorqueControllerPlugin`.
    ``torque_limit_n_m(params)``: the most torque it asks for (the brakes take the rest)."""

    make: Callable[[Any, float], Any]
    torque_limit_n_m: Callable[[Any], float]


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
        lines += [f'  {name}: BROKEN: {why}' for name, why in broken.items()]
    return '\n'.join(lines)


if __name__ == '__main__':
    # the imported module, not this __main__ copy: the entry points' objects are its classes'
    from ev_common import plugins as _installed
    print(_installed.describe())

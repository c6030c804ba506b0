"""Power devices from a maintained library of digitized datasheets: transistordatabase.

transistordatabase (PyPI, a power-electronics group's database of digitized datasheets) ships
transistor files of real modules as JSON in its package (``examples/tdb_example/``), among
them Infineon FF200R12KE3, a 1200 V, 200 A half-bridge IGBT module: IGBT and diode output
characteristics at 25 and 125 C, E_on, E_off and E_rr against current at 600 V and 125 C, and
the Foster thermal networks of both. The rig reads those files through their documented
format and does not import the package's code: it is installed without its dependencies
(``pip install --no-deps``, scripts/setup.sh), which would pull a GUI stack and a database
client the rig has no use for, and its GPL-licensed code stays out of the rig's processes.

What the plant takes of a part (:func:`load_part`, :class:`DevicePart`):

- conduction: v_CE(i) of the IGBT and v_F(i) of the diode, each a curve per junction
  temperature; at a junction temperature T_j the drop is the curves' linear interpolation in
  current, and between the two nearest temperatures linearly in T_j (:func:`drop_curve`);
- switching: E_on(i), E_off(i) of the IGBT and E_rr(i) of the diode at the datasheet's test
  voltage, scaled linearly with V_dc / V_test as the datasheet's test conditions allow
  (:func:`energy_curve`); a part with one temperature of switching data has no temperature
  scaling of it;
- the module's nominal current, its blocking voltage, the devices' T_j,max and their Foster
  networks (r_th, tau per stage).

Where a curve must be extrapolated (currents above its last point, temperatures outside its
set), it is linear with the last segment's slope and :func:`extrapolations` says so; a run's
bag records the part, the data's version and those notes (``rig.devices``).
"""
from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import importlib.util
import json
from pathlib import Path

import numpy as np

from ev_common.config import ConfigError

#: The distribution that ships the data, and the folder of its transistor files.
DATA_PACKAGE = 'transistordatabase'
DATA_FOLDER = ('examples', 'tdb_example')


class DeviceDataError(ConfigError):
    """A part or a curve the device data does not have (the message names it)."""


@dataclasses.dataclass(frozen=True)
class Curve:
    """One digitized datasheet curve: y against x (SI units), and the condition it was taken
    at: the junction temperature (degC) and, for switching energies, the test voltage (V)."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    t_j_degc: float
    v_test_v: float = 0.0


@dataclasses.dataclass(frozen=True)
class DevicePart:
    """What the plant uses of one IGBT module's data (module docstring)."""

    name: str
    manufacturer: str
    datasheet_version: str
    datasheet_date: str
    data_version: str
    i_nom_a: float
    v_max_v: float
    t_j_max_igbt_degc: float
    t_j_max_diode_degc: float
    #: output characteristics, one per junction temperature: x the current (A), y the drop (V)
    igbt_channel: tuple[Curve, ...]
    diode_channel: tuple[Curve, ...]
    #: switching energies E(i): x the current (A), y the energy (J)
    e_on: Curve
    e_off: Curve
    e_rr: Curve
    #: Foster networks: (r_th K/W, tau s) per stage, junction to case
    igbt_foster: tuple[tuple[float, float], ...]
    diode_foster: tuple[tuple[float, float], ...]
    #: the module's case to heatsink (K/W)
    r_th_cs_k_per_w: float

    def summary(self) -> dict:
        """The part, the data's version and the curves used: what a bag's metadata records."""
        def temps(curves):
            return [c.t_j_degc for c in curves]
        return {'part': self.name, 'manufacturer': self.manufacturer,
                'datasheet_version': self.datasheet_version,
                'datasheet_date': self.datasheet_date,
                'data': f'{DATA_PACKAGE} {self.data_version}',
                'i_nom_a': self.i_nom_a, 'v_max_v': self.v_max_v,
                'igbt_output_characteristic_t_j_degc': temps(self.igbt_channel),
                'diode_output_characteristic_t_j_degc': temps(self.diode_channel),
                'switching_energies': {k: {'t_j_degc': c.t_j_degc, 'v_test_v': c.v_test_v,
                                           'i_range_a': [c.x[0], c.x[-1]]}
                                       for k, c in (('e_on', self.e_on), ('e_off', self.e_off),
                                                    ('e_rr', self.e_rr))}}


def data_dir() -> Path:
    """The folder of the transistor files, found without importing the package."""
    spec = importlib.util.find_spec(DATA_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise DeviceDataError(
            f'the device data ({DATA_PACKAGE}) is not installed: pip install --no-deps '
            f'{DATA_PACKAGE}==0.5.1 (scripts/setup.sh does)')
    return Path(list(spec.submodule_search_locations)[0]).joinpath(*DATA_FOLDER)


def data_version() -> str:
    return importlib.metadata.version(DATA_PACKAGE)


@functools.lru_cache(maxsize=None)
def _read(name: str) -> dict:
    path = data_dir() / f'{name}.json'
    if not path.is_file():
        raise DeviceDataError(f'unknown device part {name!r}; the data ({DATA_PACKAGE} '
                              f'{data_version()}) has: {", ".join(available_parts())}')
    return json.loads(path.read_text())


@functools.lru_cache(maxsize=None)
def available_parts() -> tuple[str, ...]:
    """The IGBT modules of the data (the inverter model is an IGBT with a freewheeling diode;
    the data's MOSFETs and GaN parts are left out)."""
    out = []
    for path in sorted(data_dir().glob('*.json')):
        try:
            if json.loads(path.read_text()).get('type') == 'IGBT':
                out.append(path.stem)
        except (OSError, ValueError):
            continue
    return tuple(out)


def _curve(name: str, what: str, entry: dict, key: str) -> Curve:
    graph = entry.get(key)
    if not graph or len(graph) != 2 or len(graph[0]) < 2:
        raise DeviceDataError(f'device part {name!r}: no {what} curve ({key}) in the data')
    x, y = (tuple(float(v) for v in row) for row in graph)
    order = np.argsort(x, kind='stable')
    x = tuple(float(x[k]) for k in order)
    y = tuple(float(y[k]) for k in order)
    return Curve(x, y, float(entry.get('t_j') or 0.0), float(entry.get('v_supply') or 0.0))


def _channels(name: str, device: dict, what: str) -> tuple[Curve, ...]:
    curves = [_curve(name, what, c, 'graph_v_i') for c in device.get('channel') or []
              if c.get('graph_v_i')]
    if not curves:
        raise DeviceDataError(f'device part {name!r}: no {what} output characteristic '
                              '(channel graph_v_i) in the data')
    # graph_v_i is (v, i): swap to current against voltage, one per temperature
    out = {}
    for c in curves:
        order = np.argsort(c.y, kind='stable')
        out[c.t_j_degc] = Curve(tuple(c.y[k] for k in order), tuple(c.x[k] for k in order),
                                c.t_j_degc)
    return tuple(out[t] for t in sorted(out))


def _energy(name: str, device: dict, key: str) -> Curve:
    found = [e for e in device.get(key) or []
             if e.get('dataset_type') == 'graph_i_e' and e.get('graph_i_e')]
    if not found:
        raise DeviceDataError(f'device part {name!r}: no {key} curve against current '
                              '(graph_i_e) in the data')
    # the hottest set: the datasheet's worst case, the one drives are rated on
    return _curve(name, key, max(found, key=lambda e: e.get('t_j') or 0.0), 'graph_i_e')


def _foster(name: str, device: dict, what: str) -> tuple[tuple[float, float], ...]:
    f = device.get('thermal_foster') or {}
    r, tau = f.get('r_th_vector'), f.get('tau_vector')
    if not r or not tau or len(r) != len(tau):
        raise DeviceDataError(f'device part {name!r}: no {what} Foster network '
                              '(thermal_foster r_th_vector, tau_vector) in the data')
    return tuple((float(a), float(b)) for a, b in zip(r, tau))


@functools.lru_cache(maxsize=None)
def load_part(name: str) -> DevicePart:
    """The part ``name`` (a transistor file's name, e.g. ``Infineon_FF200R12KE3``); a part
    not in the data, or one without a curve the plant needs, is a :class:`DeviceDataError`
    that names it."""
    if name not in available_parts():
        raise DeviceDataError(f'unknown device part {name!r}; the data ({DATA_PACKAGE} '
                              f'{data_version()}) has these IGBT modules: '
                              f'{", ".join(available_parts())}')
    d = _read(name)
    sw, di = d.get('switch') or {}, d.get('diode') or {}
    return DevicePart(
        name, str(d.get('manufacturer') or ''), str(d.get('datasheet_version') or ''),
        str(d.get('datasheet_date') or ''), data_version(), float(d['i_cont']),
        float(d['v_abs_max']), float(sw.get('t_j_max') or 0.0), float(di.get('t_j_max') or 0.0),
        _channels(name, sw, 'IGBT'), _channels(name, di, 'diode'),
        _energy(name, sw, 'e_on'), _energy(name, sw, 'e_off'), _energy(name, di, 'e_rr'),
        _foster(name, sw, 'IGBT'), _foster(name, di, 'diode'), float(d.get('r_th_cs') or 0.0))


def _extrapolated(x: tuple[float, ...], y: tuple[float, ...], at: np.ndarray) -> np.ndarray:
    """y(at) by linear interpolation, continued linearly beyond both ends with the end
    segments' slopes."""
    xs, ys = np.asarray(x), np.asarray(y)
    out = np.interp(at, xs, ys)
    hi = at > xs[-1]
    out[hi] = ys[-1] + (at[hi] - xs[-1]) * (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])
    lo = at < xs[0]
    out[lo] = ys[0] + (at[lo] - xs[0]) * (ys[1] - ys[0]) / (xs[1] - xs[0])
    return out


def drop_curve(curves: tuple[Curve, ...], t_j_degc: float, current_a: np.ndarray
               ) -> np.ndarray:
    """The forward drop (V, >= 0) at ``current_a`` (A, >= 0) and junction temperature T_j:
    each temperature's curve interpolated in current (from (0 A, 0 V): the digitized curves
    start there or near it), then linearly in T_j between the two nearest temperatures
    (beyond the set, continued with the outer pair's slope; one curve: that curve)."""
    i = np.asarray(current_a, dtype=float)
    per_t = []
    for c in curves:
        x, y = c.x, c.y
        if x[0] > 0.0:
            x, y = (0.0, *x), (0.0, *y)
        per_t.append(np.maximum(_extrapolated(x, y, i), 0.0))
    if len(curves) == 1:
        return per_t[0]
    temps = np.array([c.t_j_degc for c in curves])
    k = int(np.clip(np.searchsorted(temps, t_j_degc) - 1, 0, len(temps) - 2))
    w = (t_j_degc - temps[k]) / (temps[k + 1] - temps[k])
    return np.maximum((1.0 - w) * per_t[k] + w * per_t[k + 1], 0.0)


def energy_curve(curve: Curve, current_a: np.ndarray) -> np.ndarray:
    """A switching energy (J, >= 0) at ``current_a`` (A, >= 0) at the curve's test voltage:
    interpolated in current, linearly to (0 A, 0 J) below its first point, continued with
    the last slope beyond its last."""
    x, y = curve.x, curve.y
    if x[0] > 0.0:
        x, y = (0.0, *x), (0.0, *y)
    return np.maximum(_extrapolated(x, y, np.asarray(current_a, dtype=float)), 0.0)


def extrapolations(part: DevicePart, t_j_degc: float, i_max_a: float) -> list[str]:
    """Where the plant's use of ``part`` at T_j up to currents ``i_max_a`` leaves the data."""
    notes = []
    for what, curves in (('IGBT output characteristic', part.igbt_channel),
                         ('diode output characteristic', part.diode_channel)):
        temps = [c.t_j_degc for c in curves]
        if not min(temps) <= t_j_degc <= max(temps):
            notes.append(f'{what}: T_j {t_j_degc:g} C outside the data\'s {temps} C, '
                         'extrapolated linearly in T_j')
        top = min(c.x[-1] for c in curves)
        if i_max_a > top:
            notes.append(f'{what}: above {top:g} A extrapolated with the last slope')
    for what, c in (('E_on', part.e_on), ('E_off', part.e_off), ('E_rr', part.e_rr)):
        if c.x[0] > 0.0:
            notes.append(f'{what}: below {c.x[0]:g} A interpolated linearly to 0 J at 0 A')
        if i_max_a > c.x[-1]:
            notes.append(f'{what}: above {c.x[-1]:g} A extrapolated with the last slope')
        if t_j_degc != c.t_j_degc:
            notes.append(f'{what}: taken at {c.t_j_degc:g} C (the data\'s only switching '
                         f'temperature), used at T_j {t_j_degc:g} C unscaled')
    return notes

"""FMI co-simulation units (FMUs) as the rig's controllers: the ``fmu`` speed controller and
the ``fmu_law`` switching law.

A controller written in Simulink, Modelica or C and exported as an FMI 2.0 co-simulation FMU
runs without a line of Python of its user's. fmpy loads the unit and calls it (ctypes); the
value arrays are allocated once, so a step costs three FMI calls (set the inputs, doStep, get
the outputs; benchmarks/fmu_benchmark.py measures them).

- ``fmu``, a speed controller, stepped once per control tick Tc: it sets the unit's two
  inputs (the wheel speed reference w* and the side's mean measured speed w, rad/s), calls
  ``fmi2DoStep(k Tc, Tc)`` and reads its output as the torque reference (N m at the motor
  shaft): T*[k] = y after u_ref = w*[k], u_meas = w[k], doStep(t_k, Tc).
- ``fmu_law``, a switching law, stepped once per switching period Ts at the period's start: its
  inputs are any of what the law measures (ev_common.topics.MEASUREMENT_CHANNELS: time, bus
  voltage, phase currents, speeds, temperatures, trip) and the tick's references
  (ev_common.plugins.LAW_REFERENCE_NAMES); its three outputs are the switch states, S = 1
  where the output is >= 0.5. The law is not compiled, so the plant's kernel cannot host it:
  it runs in the controller nodes, in the graph's switching exchange mode.

A mapping file names the variables and sets the unit's parameters (:class:`FmuMapping`,
:class:`FmuLawMapping`); the controllers file names the mapping
(``plugins: {fmu: {mapping_file: ...}}``, ``fmu_law`` alike). Each loop and each law (each
inverter, each run) gets an instance of its own, instantiated and initialised when it is
built, so no state passes from one run to the next, and the time each step is given is k Tc
(k Ts), the same on every run: a deterministic unit gives bit-identical bags.

Errors name the file and the problem, before the run: a missing file, a file that is not an
FMU, a unit without a co-simulation interface or without a binary for this platform, a
mapping that names a variable the unit does not have (or of another causality or type). A
doStep that fails during the run is a :class:`~ev_common.plugins.ControllerFault` naming the
unit and the time.
"""
from __future__ import annotations

import atexit
import dataclasses
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path

import numpy as np

from ev_common.config import ConfigError, from_mapping, read_yaml_mapping, require
from ev_common.plugins import (
    LAW_REFERENCE_NAMES,
    ControllerFault,
    SpeedControllerPlugin,
    TorqueControllerPlugin,
)
from ev_common.switching import MS_T, SwitchingLaw
from ev_common.topics import MEASUREMENT_CHANNELS
from ev_controllers.plugins import load_controller_params
from ev_controllers.speed import check_speed_error


@dataclasses.dataclass(frozen=True)
class FmuParams:
    """The plug-in's own parameters (``plugins.fmu`` or ``plugins.fmu_law``)."""

    mapping_file: str = dataclasses.field(default='', metadata={
        'description': 'the mapping file (YAML): the FMU, its variables and parameters; '
                       'absolute or relative to the working directory'})

    def __post_init__(self) -> None:
        require(bool(self.mapping_file), 'mapping_file',
                'give the mapping file of the FMU (docs/plugins.md, "An FMU as a controller")')


@dataclasses.dataclass(frozen=True)
class FmuMapping:
    """The ``fmu`` speed controller's mapping file (every key checked; paths relative to it)."""

    #: the FMU file (.fmu)
    fmu: str
    #: the FMU's input that takes the wheel speed reference w* (rad/s)
    reference: str
    #: the FMU's input that takes the measured speed w, the mean of the side's two motors (rad/s)
    measurement: str
    #: the FMU's output read as the torque reference (N m at the motor shaft)
    output: str
    #: the most torque the FMU asks for (N m): the motor follows down to -T_max, the friction
    #: brakes take what lies beyond (ev_controllers.inverter_controller.split_brake)
    torque_limit_n_m: float
    #: the FMU's parameters (variable name -> value), set before its initialisation
    parameters: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        require(self.torque_limit_n_m > 0.0, 'torque_limit_n_m',
                f'must be > 0 N m, got {self.torque_limit_n_m!r}')


#: What an ``fmu_law`` input may take: a measurement channel, or a reference of the tick.
LAW_SIGNALS = MEASUREMENT_CHANNELS + LAW_REFERENCE_NAMES


@dataclasses.dataclass(frozen=True)
class FmuLawMapping:
    """The ``fmu_law`` switching law's mapping file."""

    #: the FMU file (.fmu)
    fmu: str
    #: the FMU's inputs: variable name -> the signal it takes (:data:`LAW_SIGNALS`)
    inputs: dict
    #: the FMU's outputs read as the switch states S_a, S_b, S_c (1 where >= 0.5)
    outputs: tuple[str, str, str]
    #: the FMU's parameters (variable name -> value), set before its initialisation
    parameters: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, signal in self.inputs.items():
            require(signal in LAW_SIGNALS, f'inputs.{name}',
                    f'unknown signal {signal!r}; signals: {", ".join(LAW_SIGNALS)}')


def load_mapping(path: str | Path, cls: type = FmuMapping):
    """The mapping file read strictly into ``cls``, and its FMU's absolute path."""
    path = Path(path)
    try:
        m = from_mapping(cls, read_yaml_mapping(path, 'the FMU\'s mapping'))
    except ConfigError as exc:
        raise ConfigError(f'fmu: mapping {path}: {exc}' if path.is_file()
                          else f'fmu: mapping {exc}') from None
    fmu = Path(m.fmu) if Path(m.fmu).is_absolute() else path.parent / m.fmu
    return m, fmu.resolve()


#: Extracted FMUs of this process: (path, size, mtime) -> folder (removed at exit).
_EXTRACTED: dict[tuple, Path] = {}


def _extract(fmu: Path) -> Path:
    st = fmu.stat()
    key = (str(fmu), st.st_size, st.st_mtime_ns)
    if key not in _EXTRACTED:
        folder = Path(tempfile.mkdtemp(prefix='ev_rig_fmu_'))
        atexit.register(shutil.rmtree, folder, True)
        with zipfile.ZipFile(fmu) as z:
            z.extractall(folder)
        _EXTRACTED[key] = folder
    return _EXTRACTED[key]


def _describe(fmu: Path):
    """The FMU's model description, or a ConfigError naming what is wrong with the file."""
    from fmpy import read_model_description
    if not fmu.is_file():
        raise ConfigError(f'fmu: FMU not found: {fmu}')
    if not zipfile.is_zipfile(fmu):
        raise ConfigError(f'fmu: {fmu} is not an FMU (not a ZIP archive)')
    with zipfile.ZipFile(fmu) as z:
        if 'modelDescription.xml' not in z.namelist():
            raise ConfigError(f'fmu: {fmu} is not an FMU (no modelDescription.xml)')
    try:
        md = read_model_description(str(fmu), validate=False)
    except Exception as exc:            # fmpy raises bare Exceptions on a bad description
        raise ConfigError(f'fmu: {fmu}: its modelDescription.xml cannot be read: {exc}') \
            from None
    if md.fmiVersion != '2.0':
        raise ConfigError(f'fmu: {fmu} is FMI {md.fmiVersion}; the rig steps FMI 2.0 '
                          'co-simulation units')
    if md.coSimulation is None:
        raise ConfigError(f'fmu: {fmu} offers no co-simulation interface (model exchange '
                          'only): the rig steps a unit by its doStep, so it needs one')
    return md


class _Unit:
    """One initialised instance of an FMU: Real inputs and outputs by name, a doStep; the
    value arrays allocated once."""

    def __init__(self, fmu: Path, inputs: tuple[tuple[str, str], ...],
                 outputs: tuple[tuple[str, str], ...], parameters: dict) -> None:
        """``inputs``/``outputs``: (mapping key, variable name) each; ``parameters``: variable
        name -> value."""
        from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference
        md = _describe(fmu)
        by_name = {v.name: v for v in md.modelVariables}

        def ref(key: str, name: str, causality: str) -> int:
            v = by_name.get(name)
            if v is None:
                raise ConfigError(f'fmu: mapping {key}: {fmu.name} has no variable {name!r}; '
                                  f'its variables: {", ".join(sorted(by_name))}')
            if v.causality != causality or v.type != 'Real':
                raise ConfigError(f'fmu: mapping {key}: {name!r} is a {v.causality} '
                                  f'{v.type}; it must be a Real {causality}')
            return v.valueReference
        vr_in = [ref(k, n, 'input') for k, n in inputs]
        vr_out = [ref(k, n, 'output') for k, n in outputs]
        params = {}
        for name, value in parameters.items():
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ConfigError(f'fmu: mapping parameters.{name}: expected a number, '
                                  f'got {value!r}')
            params[ref(f'parameters.{name}', name, 'parameter')] = float(value)
        try:
            f = FMU2Slave(guid=md.guid, unzipDirectory=str(_extract(fmu)),
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName='ev_rig')
        except Exception as exc:        # no binary for this platform, a library that fails
            raise ConfigError(f'fmu: {fmu} cannot be loaded on this platform: {exc}') from None
        try:
            f.instantiate()
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            if params:
                f.setReal(list(params), list(params.values()))
            f.exitInitializationMode()
        except Exception as exc:
            raise ConfigError(f'fmu: {fmu}: initialisation failed: {exc}') from None
        weakref.finalize(self, _free, f)
        self.name = fmu.name
        self.inputs = (fmi2Real * len(vr_in))()
        self.outputs = (fmi2Real * len(vr_out))()
        self._vr_in = (fmi2ValueReference * len(vr_in))(*vr_in)
        self._vr_out = (fmi2ValueReference * len(vr_out))(*vr_out)
        self._set, self._step, self._get = f.fmi2SetReal, f.fmi2DoStep, f.fmi2GetReal
        self._c = f.component

    def step(self, t_s: float, h_s: float, what: str) -> None:
        """Set :attr:`inputs`, step the unit from ``t_s`` by ``h_s``, read :attr:`outputs`."""
        try:
            self._set(self._c, self._vr_in, len(self.inputs), self.inputs)
            self._step(self._c, t_s, h_s, 1)
            self._get(self._c, self._vr_out, len(self.outputs), self.outputs)
        except Exception as exc:
            raise ControllerFault(f'{what} {self.name}: at t = {t_s:.6f} s: {exc}') from None


def _free(f) -> None:
    try:
        f.terminate()
        f.freeInstance()
    except Exception:       # a unit that failed may refuse to terminate: it is freed all the same
        pass


class FmuSpeedLoop:
    """The ``fmu`` speed controller: one instance of the mapping's FMU (module docstring)."""

    def __init__(self, p, tc_s: float) -> None:
        m, fmu = load_mapping(p.speed_controller_params.mapping_file)
        self.unit = _Unit(fmu, (('reference', m.reference), ('measurement', m.measurement)),
                          (('output', m.output),), m.parameters)
        self.tc_s = tc_s
        self.k = 0

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        """The FMU's torque reference (N m) for this tick."""
        check_speed_error(omega_ref_rad_per_s - omega_rad_per_s, omega_ref_rad_per_s,
                          omega_rad_per_s, 'fmu')
        u = self.unit
        u.inputs[0] = omega_ref_rad_per_s
        u.inputs[1] = omega_rad_per_s
        # the tick's time as k Tc (not a running sum): the same time on every run
        u.step(self.k * self.tc_s, self.tc_s, 'speed fmu')
        self.k += 1
        return u.outputs[0]


def _torque_limit_n_m(p) -> float:
    return load_mapping(p.speed_controller_params.mapping_file)[0].torque_limit_n_m


class FmuLaw:
    """The ``fmu_law`` switching law: a Python callable with the law contract
    ``law(state, params, table, meas, out)`` (ev_common.switching), stepping one instance of the
    mapping's FMU from the period's start ``meas[MS_T]`` by Ts. ``state[0]`` counts its
    steps."""

    __name__ = 'fmu_law'

    def __init__(self, mapping_file: str, ts_s: float) -> None:
        m, fmu = load_mapping(mapping_file, FmuLawMapping)
        self.unit = _Unit(fmu, tuple((f'inputs.{n}', n) for n in m.inputs),
                          tuple((f'outputs[{i}]', n) for i, n in enumerate(m.outputs)),
                          m.parameters)
        #: per input: (from meas (True) or the law parameters, index)
        self._sources = tuple(
            (True, MEASUREMENT_CHANNELS.index(s)) if s in MEASUREMENT_CHANNELS
            else (False, LAW_REFERENCE_NAMES.index(s)) for s in m.inputs.values())
        self.ts_s = ts_s

    def __call__(self, state, params, table, meas, out) -> None:
        u = self.unit
        for i, (from_meas, j) in enumerate(self._sources):
            u.inputs[i] = meas[j] if from_meas else params[j]
        u.step(float(meas[MS_T]), self.ts_s, 'switching law fmu_law')
        for i in range(3):
            out[i] = 1 if u.outputs[i] >= 0.5 else 0
        state[0] += 1.0


def _make_law(p, ts_s: float, master_mode: int | None) -> SwitchingLaw:
    law = FmuLaw(p.torque_controller_params.mapping_file, ts_s)
    return SwitchingLaw(law, np.zeros(len(LAW_REFERENCE_NAMES)), np.zeros(1))


FMU = SpeedControllerPlugin(FmuSpeedLoop, _torque_limit_n_m, FmuParams)
FMU_LAW = TorqueControllerPlugin(LAW_REFERENCE_NAMES, ('steps',), _make_law,
                                 load_controller_params, FmuParams, switching_only=True)

"""An FMI co-simulation unit (FMU) as the rig's speed controller: the ``fmu`` plug-in.

A controller written in Simulink, Modelica or C and exported as an FMI 2.0 co-simulation FMU
runs as the speed loop of both inverter controllers. Each control tick Tc the loop sets the
FMU's two inputs (the wheel speed reference and the side's mean measured speed, rad/s), calls
``fmi2DoStep(t, Tc)`` and reads its output, the torque reference (N m at the motor shaft):

    T*[k] = y(t_k + Tc)   after   u_ref(t_k) = w*[k], u_meas(t_k) = w[k], doStep(t_k, Tc)

A small mapping file names the variables and sets the FMU's parameters (:class:`FmuMapping`);
the controllers file names the mapping (``plugins: {fmu: {mapping_file: ...}}``). Each run,
and each inverter, gets an instance of its own, instantiated and initialised when the loop is
built, so no state passes from one run to the next; the FMU's own determinism is the FMU's.
fmpy loads the unit and calls it (ctypes); the value arrays are allocated once, so a tick costs
three FMI calls (benchmarks/fmu_benchmark.py measures them).

Errors name the file and the problem, before the run: a missing file, a file that is not an
FMU, a unit without a co-simulation interface or without a binary for this platform, a
mapping that names a variable the unit does not have (or of the wrong causality). A doStep
that fails during the run is a :class:`~ev_common.plugins.ControllerFault` naming the time.
"""
from __future__ import annotations

import atexit
import dataclasses
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path

from ev_common.config import ConfigError, from_mapping, read_yaml_mapping, require
from ev_common.plugins import ControllerFault, SpeedControllerPlugin


@dataclasses.dataclass(frozen=True)
class FmuParams:
    """The ``fmu`` plug-in's own parameters (``plugins.fmu`` in the controllers file)."""

    mapping_file: str = dataclasses.field(default='', metadata={
        'description': 'the mapping file (YAML, FmuMapping): the FMU, its variables and '
                       'parameters; absolute or relative to the working directory'})

    def __post_init__(self) -> None:
        require(bool(self.mapping_file), 'mapping_file',
                'give the mapping file of the FMU (docs/plugins.md, "An FMU as a controller")')


@dataclasses.dataclass(frozen=True)
class FmuMapping:
    """What the mapping file says (every key checked; paths relative to the file)."""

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


def load_mapping(path: str | Path) -> tuple[FmuMapping, Path]:
    """The mapping file read strictly, and its FMU's absolute path."""
    path = Path(path)
    try:
        m = from_mapping(FmuMapping, read_yaml_mapping(path, 'the FMU\'s mapping'))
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


def _variables(md, m: FmuMapping, fmu: Path) -> tuple[int, int, int, dict[int, float]]:
    """Value references of the reference, measurement and output, and the parameters'."""
    by_name = {v.name: v for v in md.modelVariables}

    def ref(name: str, key: str, causalities: tuple[str, ...]) -> int:
        v = by_name.get(name)
        if v is None:
            raise ConfigError(f'fmu: mapping {key}: {fmu.name} has no variable {name!r}; its '
                              f'variables: {", ".join(sorted(by_name))}')
        if v.causality not in causalities or v.type != 'Real':
            raise ConfigError(f'fmu: mapping {key}: {name!r} is a {v.causality} '
                              f'{v.type}; it must be a Real {" or ".join(causalities)}')
        return v.valueReference
    params = {}
    for name, value in m.parameters.items():
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ConfigError(f'fmu: mapping parameters.{name}: expected a number, '
                              f'got {value!r}')
        params[ref(name, f'parameters.{name}', ('parameter',))] = float(value)
    return (ref(m.reference, 'reference', ('input',)),
            ref(m.measurement, 'measurement', ('input',)),
            ref(m.output, 'output', ('output',)), params)


class FmuSpeedLoop:
    """One instance of the mapping's FMU, stepped once per control tick (module docstring)."""

    def __init__(self, p, tc_s: float) -> None:
        from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference
        mapping_file = p.speed_controller_params.mapping_file
        m, fmu = load_mapping(mapping_file)
        md = _describe(fmu)
        vr_ref, vr_meas, vr_out, params = _variables(md, m, fmu)
        folder = _extract(fmu)
        identifier = md.coSimulation.modelIdentifier
        try:
            self._fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                                  modelIdentifier=identifier, instanceName='ev_rig')
        except Exception as exc:        # no binary for this platform, a library that fails
            raise ConfigError(f'fmu: {fmu} cannot be loaded on this platform: {exc}') from None
        f = self._fmu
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
        self.fmu_path = fmu
        self.tc_s = tc_s
        self.t_s = 0.0
        self.k = 0
        self._in_vr = (fmi2ValueReference * 2)(vr_ref, vr_meas)
        self._in = (fmi2Real * 2)()
        self._out_vr = (fmi2ValueReference * 1)(vr_out)
        self._out = (fmi2Real * 1)()
        self._set, self._step, self._get = f.fmi2SetReal, f.fmi2DoStep, f.fmi2GetReal
        self._c = f.component
        self.torque_limit_n_m = m.torque_limit_n_m

    def step(self, omega_ref_rad_per_s: float, omega_rad_per_s: float) -> float:
        """The FMU's torque reference (N m) for this tick."""
        e = omega_ref_rad_per_s - omega_rad_per_s
        if e != e or e in (float('inf'), float('-inf')):
            raise ValueError(f'speed fmu: non-finite speed error from reference '
                             f'{omega_ref_rad_per_s!r} and measurement {omega_rad_per_s!r}')
        self._in[0] = omega_ref_rad_per_s
        self._in[1] = omega_rad_per_s
        # the tick's time as k Tc (not a running sum): the same time on every run
        t = self.k * self.tc_s
        try:
            self._set(self._c, self._in_vr, 2, self._in)
            self._step(self._c, t, self.tc_s, 1)
            self._get(self._c, self._out_vr, 1, self._out)
        except Exception as exc:
            raise ControllerFault(f'speed fmu {self.fmu_path.name}: at t = {t:.6f} s: '
                                  f'{exc}') from None
        self.k += 1
        return self._out[0]


def _free(f) -> None:
    try:
        f.terminate()
        f.freeInstance()
    except Exception:       # a unit that failed may refuse to terminate: it is freed all the same
        pass


def _torque_limit_n_m(p) -> float:
    return load_mapping(p.speed_controller_params.mapping_file)[0].torque_limit_n_m


FMU = SpeedControllerPlugin(FmuSpeedLoop, _torque_limit_n_m, FmuParams)

"""Strict loading of frozen parameter dataclasses from mappings and ROS 2 parameter files.

The rig's YAML files use the ROS 2 ``--params-file`` layout, so that one file serves the composed
runner and the node::

    plant:                      # node name (or "/**")
      ros__parameters:
        motor:                  # one section per dataclass field of a composite
          r_s_ohm: 0.2147

Every key must name a field: an unknown or misspelt key is an error that names it and lists the
valid ones, a missing key without a default is an error, and a value of the wrong type is an error.
Nothing is filled in silently except dataclass defaults, which are documented on the field.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import sys
import types
import typing
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

#: The rig's nodes that read each kind of its parameter files (their ``--params-file``).
PLANT_FILE_NODES = ('plant',)
CONTROLLER_FILE_NODES = ('differential', 'inverter_controller')
DRIVER_FILE_NODES = ('driver',)


class ConfigError(ValueError):
    """A parameter file or mapping does not describe a valid configuration."""


def _type_name(tp: Any) -> str:
    return getattr(tp, '__name__', str(tp))


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Convert a YAML scalar or list to the annotated field type, or raise naming ``where``."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        # ``float | None``: an optional override (None: not overridden); nothing else is a union
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(inner) != 1:
            raise ConfigError(f'{where}: unsupported field type {tp!r}')
        return None if value is None else _coerce(value, inner[0], where)
    if tp is dict or origin is dict:
        # a mapping whose keys the owner checks (a plug-in's own section, by plug-in name)
        if not isinstance(value, Mapping):
            raise ConfigError(f'{where}: expected a mapping, got {value!r}')
        return dict(value)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f'{where}: expected a mapping for {_type_name(tp)}, got {value!r}')
        return from_mapping(tp, value, where)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f'{where}: expected a list, got {value!r}')
        elem = args[0]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, elem, f'{where}[{i}]') for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f'{where}: expected {len(args)} values, got {len(value)}')
        return tuple(_coerce(v, a, f'{where}[{i}]') for i, (v, a) in enumerate(zip(value, args)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{where}: expected a number, got {value!r}')
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f'{where}: must be finite, got {value!r}')
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{where}: expected an integer, got {value!r}')
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f'{where}: expected true or false, got {value!r}')
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f'{where}: expected a string, got {value!r}')
        return value
    raise ConfigError(f'{where}: unsupported field type {tp!r}')


def from_mapping(cls: type, mapping: Mapping[str, Any], where: str = '') -> Any:
    """Build the frozen dataclass ``cls`` from ``mapping``, strictly.

    Unknown keys, missing required keys and wrong types raise :class:`ConfigError` with the dotted
    path of the offending key. Field validation (``__post_init__``) errors are re-raised with the
    path prefixed.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    prefix = f'{where}.' if where else ''
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(
            f'unknown parameter {prefix}{unknown[0]!s} for {cls.__name__}; '
            f'valid keys: {", ".join(sorted(fields))}')
    kwargs = {}
    for name, field in fields.items():
        if name in mapping:
            kwargs[name] = _coerce(mapping[name], hints[name], f'{prefix}{name}')
        elif (field.default is dataclasses.MISSING
              and field.default_factory is dataclasses.MISSING):
            raise ConfigError(f'missing parameter {prefix}{name} for {cls.__name__}')
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f'{prefix}{exc}' if prefix else str(exc)) from None


def to_mapping(obj: Any) -> dict:
    """Plain nested dict (lists for tuples) of a dataclass: what :func:`from_mapping` reads."""
    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        return v
    return conv(obj)


#: PyYAML's safe loader on libyaml's parser where PyYAML was built with it (the same documents
#: and marks, ~10x faster: a sweep resolves its configuration files once per run).
SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_load(text: str):
    """``yaml.safe_load`` with :data:`SAFE_LOADER`."""
    return yaml.load(text, Loader=SAFE_LOADER)


def read_yaml_mapping(path: str | Path, what: str, error: type = None,
                      load=safe_load) -> dict:
    """The top-level mapping of a YAML file; ``error`` (default ConfigError) names the file
    when it is missing, does not parse, or is not a mapping (of ``what``). ``load``: the
    parser (text -> document), the safe loader (:func:`safe_load`) unless told."""
    error = error or ConfigError
    path = Path(path)
    if not path.is_file():
        raise error(f'file not found: {path}')
    try:
        doc = load(path.read_text())
    except UnicodeDecodeError as exc:
        raise error(f'{path}: not a text file (not UTF-8 at byte {exc.start}); expected YAML'
                    ) from None
    except yaml.YAMLError as exc:
        # one line: where, and what the parser expected
        mark = getattr(exc, 'problem_mark', None)
        at = f':{mark.line + 1}:{mark.column + 1}' if mark is not None else ''
        what_went_wrong = ' '.join(str(getattr(exc, 'problem', None) or exc).split())
        raise error(f'{path}{at}: not valid YAML: {what_went_wrong}') from None
    if not isinstance(doc, Mapping):
        raise error(f'{path}: expected a mapping of {what} at the top level')
    return dict(doc)


def name_list(value: str, known, what: str) -> list[str]:
    """The names of a comma-separated command-line list, each one of ``known``."""
    names = [v.strip() for v in value.split(',') if v.strip()]
    bad = [v for v in names if v not in known]
    if bad or not names:
        raise ConfigError(f'unknown {what} {bad}; known: {", ".join(known)}')
    return names


#: rcl's words for true and false (rcl_yaml_param_parser, parse.c get_value); only unquoted.
_RCL_TRUE = frozenset('Y y yes Yes YES true True TRUE on On ON'.split())
_RCL_FALSE = frozenset('N n no No NO false False FALSE off Off OFF'.split())
_RCL_INF = frozenset(f'{s}.{i}' for s in ('', '+', '-') for i in ('inf', 'Inf', 'INF'))
#: What C's strtol (base 0) and strtod read whole (their endptr at the end).
_STRTOL = re.compile(r'[ \t\n\v\f\r]*[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)')
_STRTOD = re.compile(r'[ \t\n\v\f\r]*[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf|infinity'
                     r'|nan(\([0-9A-Za-z_]*\))?)', re.IGNORECASE)
_STRTOD_HEX = re.compile(r'[ \t\n\v\f\r]*[+-]?0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)'
                         r'([pP][+-]?\d+)?')


def rcl_scalar(text: str, quoted: bool, where: str) -> Any:
    """A YAML scalar of a params file typed as rcl types it (parse.c ``get_value``), which is
    how a node started with ``--params-file`` gets it: quoted is a string; else a bool word,
    then an integer C's strtol (base 0: ``0x10`` is 16, ``010`` is 8) reads whole and in
    range, then a double strtod reads whole without overflow (``5e-5``, ``1.``, ``.inf``),
    else a string (``1_000`` and ``1e999`` stay strings). PyYAML's YAML 1.1 rules differ
    (``5e-5`` is a string there, ``1_000`` an integer)."""
    if quoted:
        return text
    if text == '':
        raise ConfigError(f'{where}: no value (rcl refuses an empty value)')
    if text in _RCL_TRUE:
        return True
    if text in _RCL_FALSE:
        return False
    if _STRTOL.fullmatch(text):
        body = text.strip()
        sign, digits = (-1, body[1:]) if body[0] == '-' else (1, body.lstrip('+'))
        base = 16 if digits[:2] in ('0x', '0X') else 8 if len(digits) > 1 and digits[0] == '0' \
            else 10
        value = sign * int(digits, base)
        if -2 ** 63 <= value < 2 ** 63:          # else strtol's ERANGE: not an integer
            return value
    if text in _RCL_INF:
        return -math.inf if text[0] == '-' else math.inf
    if _STRTOD_HEX.fullmatch(text):
        body = text.strip()
        value = float.fromhex(body if 'p' in body.lower() else body + 'p0')
    elif _STRTOD.fullmatch(text):
        value = float(text.strip().split('(')[0])
    else:
        return text
    # strtod's ERANGE (overflow to inf, underflow below the normal range): rcl keeps the text
    literal_inf = 'inf' in text.lower()
    if (math.isinf(value) and not literal_inf) or (0.0 < abs(value) < sys.float_info.min) or (
            value == 0.0 and re.search(r'[1-9]', text.lower().split('e')[0].split('p')[0])
            and not text.strip().lower().startswith(('0x',))):
        return text
    return value


def _rcl_node(node: yaml.Node, where: str) -> Any:
    """A composed YAML node as rcl reads a params file: mappings of names, sequences of one
    scalar type (an array parameter), scalars by :func:`rcl_scalar`."""
    if isinstance(node, yaml.MappingNode):
        return {str(k.value): _rcl_node(v, f'{where}.{k.value}' if where else str(k.value))
                for k, v in node.value}
    if isinstance(node, yaml.SequenceNode):
        items = [_rcl_node(v, f'{where}[{i}]') for i, v in enumerate(node.value)]
        kinds = {type(v) for v in items}
        if len(kinds) > 1 or any(isinstance(v, (dict, list)) for v in items):
            raise ConfigError(f'{where}: a list parameter holds values of one type (rcl refuses '
                              f'mixed {sorted(k.__name__ for k in kinds)})')
        return items
    return rcl_scalar(node.value, node.style in ("'", '"'), where)


def read_params_file(path: str | Path) -> dict:
    """The top-level mapping of a ROS 2 params file, its values typed as rcl types them
    (:func:`rcl_scalar`): what a node given the file with ``--params-file`` reads."""
    def load(text: str):
        node = yaml.compose(text, Loader=SAFE_LOADER)
        try:
            return _rcl_node(node, '') if node is not None else None
        except ConfigError as exc:
            raise ConfigError(f'{path}: {exc}') from None
    return read_yaml_mapping(path, 'node names', load=load)


def read_ros_params(path: str | Path, node_name: str, required: bool = True) -> dict:
    """The ``ros__parameters`` of ``node_name`` in one ROS 2 params file: every section that
    configures it (:func:`_section_keys`) merged in the order the sections appear, as rcl
    applies them; ``{}`` if the file has none and not ``required``."""
    return read_layered_params([path], node_name, required)


def _section_params(path: str | Path, doc: Mapping, key: str) -> dict:
    """The ``ros__parameters`` mapping of section ``key`` of a params file's ``doc``."""
    section = doc[key]
    if not isinstance(section, Mapping) or 'ros__parameters' not in section:
        raise ConfigError(f'{path}: section {key!r} has no ros__parameters mapping')
    params = section['ros__parameters']
    if not isinstance(params, Mapping):
        raise ConfigError(f'{path}: {key}.ros__parameters must be a mapping')
    return dict(params)


def _section_keys(node_name: str) -> tuple[str, ...]:
    """The top-level keys of a ROS 2 params file that configure ``node_name``."""
    return (node_name, f'/{node_name}', f'/**/{node_name}', '/**')


def check_sections(path: str | Path | Sequence[str | Path], node_names: Sequence[str],
                   what: str) -> None:
    """Every section of every file of a layered parameter set configures one of
    ``node_names`` (the nodes that read these files), and each file configures at least one.
    ROS 2 ignores a section for another node without a word (one file may serve many nodes),
    so a section written for a node that never reads the file (``driver:`` in the plant's
    file, a misspelt ``plnat:``), or a controllers overlay given as the plant's file, would
    silently not be applied: each is a ConfigError naming the file and the section."""
    keys = {k: n for n in node_names for k in _section_keys(n)}
    for f in params_files(path):
        if not f.is_file():
            raise ConfigError(f'parameter file not found: {f}')
        doc = read_params_file(f)
        if not any(k in keys for k in doc):
            raise ConfigError(f'{f}: given as {what}, but it configures none of '
                              f'{", ".join(node_names)} (its sections: '
                              f'{", ".join(map(str, doc)) or "none"}): it would not be applied')
        for k in doc:
            if k not in keys:
                raise ConfigError(
                    f'{f}: section {k!r} configures no node that reads {what} (read by '
                    f'{", ".join(node_names)}; a section is one of '
                    f'{", ".join(sorted(keys))}): it would not be applied')
            _section_params(f, doc, k)


def require(condition: bool, field: str, message: str) -> None:
    """Validation helper for ``__post_init__``: raise a ConfigError naming ``field``."""
    if not condition:
        raise ConfigError(f'{field}: {message}')


def config_dir() -> Path:
    """The rig's ``ros2_ws/config`` directory: ``$RIG_CONFIG_DIR`` or found above this file."""
    env = os.environ.get('RIG_CONFIG_DIR')
    if env:
        return Path(env)
    for parent in Path(__file__).resolve().parents:
        candidate = parent / 'ros2_ws' / 'config'
        if candidate.is_dir():
            return candidate
    raise ConfigError('cannot find ros2_ws/config above the ev_common package; '
                      'set RIG_CONFIG_DIR to the directory that holds the parameter files')


def params_files(path: str | Path | Sequence[str | Path]) -> list[Path]:
    """The files of a layered parameter set: a path, a ``os.pathsep``-separated list of paths
    (``controllers.yaml:controllers_vehicle.yaml``, as the nodes' string parameters carry it)
    or a sequence of paths. Later files override earlier ones key by key, as repeated
    ``--params-file`` arguments do for a ROS 2 node."""
    if isinstance(path, (str, Path)):
        parts = [p for p in str(path).split(os.pathsep) if p]
    else:
        parts = [str(p) for p in path]
    if not parts:
        raise ConfigError('no parameter file given')
    return [Path(p) for p in parts]


def merge_params(base: Mapping, overlay: Mapping) -> dict:
    """``base`` with ``overlay`` applied key by key (nested mappings merge, values replace):
    the flattened ``a.b.c`` parameter names of ROS 2, where a later file wins."""
    out = dict(base)
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_params(out[key], value)
        else:
            out[key] = value
    return out


def read_layered_params(path: str | Path | Sequence[str | Path], node_name: str,
                        required: bool = True) -> dict:
    """The ``ros__parameters`` of ``node_name`` over the files of ``path``, as a node started
    with one ``--params-file`` per file gets them: rcl keeps one entry per section name, in the
    order the names first appear over all the files (a later file's section of a name updates
    that entry, key by key), and the node takes every entry that configures it in that order,
    later entries' keys winning. So ``/**`` then ``plant`` in a file gives ``plant``'s values,
    ``plant`` then ``/**`` gives ``/**``'s (a test checks this against rcl itself). The first
    file must configure the node (when ``required``); an overlay need not."""
    files = params_files(path)
    keys = _section_keys(node_name)
    entries: dict[str, dict] = {}
    for i, f in enumerate(files):
        if not f.is_file():
            raise ConfigError(f'parameter file not found: {f}')
        doc = read_params_file(f)
        found = [k for k in doc if k in keys]
        if i == 0 and required and not found:
            raise ConfigError(f'{f}: no section for node {node_name!r} (nor "/**"); '
                              f'sections present: {", ".join(map(str, doc))}')
        for key in found:
            entries[key] = merge_params(entries.get(key, {}), _section_params(f, doc, key))
    merged: dict = {}
    for params in entries.values():
        merged = merge_params(merged, params)
    return merged


def load_params(cls: type, path: str | Path | Sequence[str | Path], node_name: str) -> Any:
    """``cls`` from the ``node_name`` section of a ROS 2 params file, or of several layered
    ones (:func:`params_files`); errors name the files."""
    try:
        return from_mapping(cls, read_layered_params(path, node_name))
    except ConfigError as exc:
        names = ' + '.join(str(f) for f in params_files(path))
        raise ConfigError(f'{names}: {exc}') from None

"""The rig's command-line vocabulary: one flag for one thing on every entry point
(``ev_rig.run``, ``ev_rig.graph``, ``ev_rig.compare``, ``ev_rig.wltp``, ``ev_rig.vmsc``).

| flag | what |
|---|---|
| ``--scenario NAME|FILE`` | a shipped scenario or a scenario file; the other options override it |
| ``--route ROUTE`` | a shipped route or cycle, or a .yaml route / .csv trace |
| ``--mechanics`` | motor_only or vehicle |
| ``--duration S`` | simulated seconds |
| ``--torque-controller`` | a torque controller (a study: a comma-separated list) |
| ``--speed-controller`` | a speed controller (a study: a comma-separated list) |
| ``--controller-pairs T:S,...`` | torque:speed controller pairs (a study of strategies) |
| ``--master-strategy`` | vmsc, fixed_front, fixed_rear, mean (a study: a list) |
| ``--plant-params FILES`` | plant parameter files, ``:``-separated and layered |
| ``--controller-params FILES`` | controller files instead of the rig's defaults, layered |
| ``--controller-overlay FILES`` | controller files layered over the defaults (or the above) |
| ``--out PATH`` | the bag or the study's folder |
| ``--live [HOST:]PORT`` | stream the run to Foxglove |

An entry point adds the ones it takes with :func:`add`; a spelling an entry point used
before is kept as an alias (``--torque``, ``--speed``, ``--combos``, ``--strategies``) and its
``--help`` says so.
"""
from __future__ import annotations

import argparse

#: Spellings entry points used before, by flag: accepted still, named in --help.
ALIASES = {'--torque-controller': ('--torque',), '--speed-controller': ('--speed',),
           '--controller-pairs': ('--combos',), '--master-strategy': ('--strategies',)}


def _alias_note(flag: str) -> str:
    old = ALIASES.get(flag, ())
    return f' ({", ".join(old)}: the old spelling, accepted for one more release)' if old else ''


def controller_pairs(text: str) -> list[tuple[str, str]]:
    """``T:S,...`` as (torque, speed) controller pairs."""
    from ev_common.plugins import speed_controllers, torque_controllers
    torques, speeds = tuple(torque_controllers()), tuple(speed_controllers())
    out = []
    for part in text.split(','):
        t, _sep, s = part.partition(':')
        if t not in torques or s not in speeds:
            raise argparse.ArgumentTypeError(
                f'{part!r}: expected torque:speed with torque one of {", ".join(torques)} and '
                f'speed one of {", ".join(speeds)}')
        out.append((t, s))
    return out


def add(ap: argparse.ArgumentParser, *names: str, lists: bool = False,
        defaults: dict | None = None, helps: dict | None = None) -> None:
    """Add the options ``names`` (the flags without ``--``) to ``ap`` in the rig's
    vocabulary. ``lists``: a study, whose controller and strategy options take comma-separated
    lists; ``defaults`` and ``helps``: an entry point's own default or help of an option."""
    from ev_controllers.params import MASTER_STRATEGIES
    defaults, helps = defaults or {}, helps or {}
    several = 'comma-separated, ' if lists else ''
    table: dict[str, tuple[dict, str]] = {
        'scenario': ({}, 'a scenario file or the name of a shipped one (ros2_ws/config/'
                         'scenarios); the other options override its fields'),
        'route': ({}, 'a shipped route or cycle (paper_route, wltc_class3b, ...) or a .yaml '
                      'route / .csv trace file'),
        'mechanics': ({'choices': ('motor_only', 'vehicle')},
                      'mechanics mode (default: as in the plant parameter file)'),
        'duration': ({'type': float}, 'simulated seconds (default: the whole route)'),
        'torque-controller': ({}, f'torque controller(s), {several}a registered name (dtc, '
                                  'dtfc, dtnc or a plug-in\'s; default: as configured)'),
        'speed-controller': ({}, f'speed controller(s), {several}a registered name (pi, fl, '
                                 'ann or a plug-in\'s; default: as configured)'),
        'controller-pairs': ({'type': controller_pairs},
                             'torque:speed controller pairs, comma-separated'),
        'master-strategy': ({} if lists else {'choices': MASTER_STRATEGIES},
                            f'master strategy(ies), {several}one of '
                            f'{", ".join(MASTER_STRATEGIES)} (default: as configured)'),
        'plant-params': ({}, 'plant parameter file(s), ":"-separated and layered, later ones '
                             'overriding (default: ros2_ws/config/plant.yaml)'),
        'plant-overlay': ({}, 'plant parameter file(s) layered over the plant files in force '
                              '(plant.yaml, or a scenario\'s own), ":"-separated (e.g. '
                              'ros2_ws/config/motor_thermal.plant.yaml)'),
        'controller-params': ({}, 'controller parameter file(s) instead of the rig\'s, '
                                  '":"-separated and layered (default: ros2_ws/config/'
                                  'controllers.yaml, plus controllers_vehicle.yaml in vehicle '
                                  'mode)'),
        'controller-overlay': ({}, 'controller file(s) layered over the controller files in '
                                   'force (the defaults for each run\'s mechanics, or '
                                   '--controller-params), ":"-separated (e.g. '
                                   'ros2_ws/config/controllers_loss_min_flux.yaml)'),
        'live': ({'nargs': '?', 'const': '', 'metavar': '[HOST:]PORT'},
                 'stream the run to Foxglove while it goes (ev_rig.graph.live; default '
                 '127.0.0.1:8765); open ws://HOST:PORT in Foxglove'),
    }
    for name in names:
        kwargs, text = table[name]
        flag = f'--{name}'
        kwargs = dict(kwargs)
        if name in defaults:
            kwargs['default'] = defaults[name]
        ap.add_argument(flag, *ALIASES.get(flag, ()), dest=name.replace('-', '_'),
                        help=helps.get(name, text) + _alias_note(flag), **kwargs)


"""The composed runner reads parameter files exactly as a node does: the reference is rcl
itself, a node in a private rclpy context started with the same ``--params-file`` arguments
(what ros2_ws/nodes/*.sh pass), over a set of tricky files: values that YAML 1.1 and rcl type
differently, ``/**`` and the node's own section in both orders, layered files, and a node in a
namespace (the inverter controllers, /left and /right, configured by ``/**/inverter_controller``).
"""
import math

import pytest

from ev_common.config import ConfigError, config_dir, read_layered_params
from ev_common.ros import unflatten

#: Scalars whose type rcl decides otherwise than PyYAML (YAML 1.1), or that are edge cases of
#: C's strtol / strtod, which rcl uses.
TRICKY_VALUES = ['5e-5', '1e3', '1.', '.5', '-.5', '+3', '0x10', '010', '08', '1_000', '.inf',
                 '-.Inf', '1e999', '1e-400', 'yes', 'Off', 'y', '~', 'null', "'5e-5'", '"12"',
                 '0x1p3', 'nan', 'infinity', '[1, 2, 3]', '[1.5, 2.0]', '[a, b]', '2024-01-01']


def rcl_params(files, name, namespace='/'):
    """A node's parameters as rcl gives them for ``--params-file`` of each of ``files``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    ctx = Context()
    rclpy.init(context=ctx, args=['--ros-args'] + [a for f in files
                                                   for a in ('--params-file', str(f))])
    try:
        node = Node(name, namespace=namespace, context=ctx, enable_rosout=False,
                    automatically_declare_parameters_from_overrides=True,
                    start_parameter_services=False)
        out = {k: p.value for k, p in node.get_parameters_by_prefix('').items()
               if k not in ('use_sim_time', 'start_type_description_service')}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in out.items()}


def flat(d, prefix=''):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def same(a, b) -> bool:
    """Equal values, NaN equal to NaN, and of the same type (5e-5 a float, not a string)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return type(a) is type(b) and a == b


def assert_as_rcl(files, name, namespace='/'):
    ours = flat(read_layered_params([str(f) for f in files], name))
    theirs = rcl_params(files, name, namespace)
    assert ours.keys() == theirs.keys()
    bad = {k: (ours[k], theirs[k]) for k in ours if not same(ours[k], theirs[k])}
    assert not bad, bad


def test_values_are_typed_as_rcl_types_them(tmp_path):
    f = tmp_path / 'values.yaml'
    f.write_text('plant:\n  ros__parameters:\n' + ''.join(
        f'    v{i}: {v}\n' for i, v in enumerate(TRICKY_VALUES)) + '    nested:\n'
        '      ts_s: 5e-5\n')
    assert_as_rcl([f], 'plant')
    # the value that motivated this: a switching period written without a dot is a number
    assert read_layered_params([str(f)], 'plant')['nested']['ts_s'] == 5e-5


@pytest.mark.parametrize('layout', ['wildcard_first', 'node_first', 'layered',
                                    'layered_wildcard_last', 'three_forms'])
def test_sections_are_merged_in_rcls_order(tmp_path, layout):
    """Which section wins where a key is in several: rcl's order (first appearance of each
    section name over all files), not 'the node's own last'."""
    a, b = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    sec = {'w': '/**:\n  ros__parameters:\n    x: 1\n    y: 1\n',
           'n': 'plant:\n  ros__parameters:\n    x: 2\n',
           's': '/plant:\n  ros__parameters:\n    y: 3\n    z: 3\n',
           'g': '/**/plant:\n  ros__parameters:\n    z: 4\n    x: 4\n'}
    files = {'wildcard_first': [sec['w'] + sec['n']], 'node_first': [sec['n'] + sec['w']],
             'layered': [sec['w'] + sec['n'], sec['w'].replace('1', '5')],
             'layered_wildcard_last': [sec['n'], sec['w']],
             'three_forms': [sec['g'] + sec['n'], sec['s'] + sec['w']]}[layout]
    paths = []
    for path, text in zip((a, b), files):
        path.write_text(text)
        paths.append(path)
    assert_as_rcl(paths, 'plant')


def test_the_shipped_files_read_as_the_nodes_read_them():
    """Every shipped parameter set, layered as the launcher layers it, for every node that
    reads it: the plant, the differential and both inverter controllers (in /left and
    /right, from their /**/inverter_controller section)."""
    cfg = config_dir()
    plant_sets = [['plant.yaml']] + [['plant.yaml', p.name]
                                     for p in sorted(cfg.glob('*.plant.yaml'))]
    assert len(plant_sets) > 6
    for names in plant_sets:
        assert_as_rcl([cfg / n for n in names], 'plant')
    controller_sets = [['controllers.yaml'], ['controllers.yaml', 'dtfc_symmetric.yaml']] + [
        ['controllers.yaml', p.name] for p in sorted(cfg.glob('controllers_*.yaml'))]
    assert len(controller_sets) > 7
    for names in controller_sets:
        files = [cfg / n for n in names]
        assert_as_rcl(files, 'differential')
        for side in ('/left', '/right'):
            assert_as_rcl(files, 'inverter_controller', side)


def test_a_list_of_mixed_types_is_refused_as_rcl_refuses_it(tmp_path):
    f = tmp_path / 'mixed.yaml'
    f.write_text('plant:\n  ros__parameters:\n    v: [1, a]\n')
    with pytest.raises(ConfigError, match='a list parameter holds values of one type'):
        read_layered_params([str(f)], 'plant')
    import rclpy
    from rclpy.context import Context
    with pytest.raises(Exception, match='Sequence should be of same type'):
        rclpy.init(context=Context(), args=['--ros-args', '--params-file', str(f)])
    assert unflatten({'a.b': 1}) == {'a': {'b': 1}}

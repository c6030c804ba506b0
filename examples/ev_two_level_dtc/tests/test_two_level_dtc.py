"""SIL tests of the example controllers, written as a user of the rig writes them: the ``sil``
fixture (ev_rig.testing) runs a scenario through the composed runner or the node graph and
hands back the bag, its metrics and its data.

Run them with the package installed next to the rig (``pip install -e examples/ev_two_level_dtc``
in the rig's venv): ``python -m pytest examples/ev_two_level_dtc/tests``.
"""
import numpy as np
import pytest
import yaml
from ev_two_level_dtc.speed import Pi2DofParams

DURATION_S = 1.0
#: A setpoint weight other than the default, set through the plug-in's own section.
WEIGHT = 0.25


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    from ev_rig.testing import run_sil
    out = tmp_path_factory.mktemp('runs')
    overlay = out / 'weight.controllers.yaml'
    overlay.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'plugins': {'pi2dof': {'setpoint_weight': WEIGHT}}}}}))
    return {name: run_sil(out / name, duration_s=DURATION_S, **fields) for name, fields in (
        ('dtc', {}), ('dtc2', {'torque_controller': 'dtc2'}),
        ('pi2dof', {'speed_controller': 'pi2dof'}),
        ('pi2dof_weighted', {'speed_controller': 'pi2dof',
                             'controller_overlays': str(overlay)}))}


def test_dtc2_never_applies_a_zero_vector(runs):
    """The law's defining property, from the vectors it recorded (law state ``vector``, at
    every tick's end): only active vectors V1..V6, where the paper's DTC also rests on V0 and
    V7 inside its torque band."""
    for side in ('left', 'right'):
        mine = runs['dtc2'].data.law_state[side]['vector'][1:]
        paper = runs['dtc'].data.law_state[side]['vector'][1:]
        assert set(np.unique(mine)) <= {1, 2, 3, 4, 5, 6}, side
        assert set(np.unique(paper)) & {0, 7}, side


def test_dtc2_holds_the_speed_like_the_paper_law(runs):
    """Both laws give the same speed loop the torque it asks for on average: the steady-state
    speed error of every motor stays under 1 % (the paper's criterion for its speed loops)."""
    for m in runs['dtc2'].metrics.motors:
        assert m.steady_state_error_percent < 1.0, m.wheel


@pytest.mark.parametrize('run, weight', [('pi2dof', Pi2DofParams().setpoint_weight),
                                          ('pi2dof_weighted', WEIGHT)])
def test_pi2dof_kicks_a_reference_step_by_its_setpoint_weight(runs, run, weight):
    """At the first tick with a reference (from standstill, integrator empty) a PI asks
    kp w*, the setpoint-weighted one kp b w*: the torque references' ratio is b, exactly (the
    brake takes nothing at a positive reference), whether b is the plug-in's default or its
    section's; the bag's metadata names the b in force."""
    pi, mine = runs['dtc'].data, runs[run].data
    k = int(np.argmax(pi.wheel_ref[:, 0] > 0.0))
    assert pi.wheel_ref[k, 0] > 0.0 and np.array_equal(pi.wheel_ref[k], mine.wheel_ref[k])
    assert mine.torque_ref[k, 0] == pytest.approx(weight * pi.torque_ref[k, 0], rel=1e-12)
    assert mine.metadata['rig.inverter_controller']['plugins'] == {
        'pi2dof': {'setpoint_weight': weight}}


def test_the_plug_ins_run_through_the_graph(sil, runs):
    """The same controllers as separate node processes: the plant hosts dtc2 from the registry
    (it imports no controller package) and the bag holds the composed runner's messages."""
    from ev_common.bag import topic_digests
    from ev_common.topics import TOPICS
    r = sil(through='graph', torque_controller='dtc2', speed_controller='pi2dof',
            duration_s=0.1)
    assert set(r.exit_codes.values()) == {0}
    composed = sil(torque_controller='dtc2', speed_controller='pi2dof', duration_s=0.1)
    # the graph may answer the final output (inputs stamped t_N): compare up to it
    graph = topic_digests(r.bag, {t.name: 100_000_000 for t in TOPICS
                                  if t.schedule.endswith('_input')})
    assert graph == topic_digests(composed.bag)
    assert r.metrics.torque_controller == 'dtc2' and r.metrics.speed_controller == 'pi2dof'

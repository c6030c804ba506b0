"""The SIL testing API a controller package's CI uses (ev_rig.testing): topics as arrays,
fault injection at a simulated time, the exchange mode, the graph-versus-composed comparison,
file layering through the graph, runs shared between tests, scenario parametrisation and a
DDS domain per pytest-xdist worker."""
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from ev_rig.compose.scenario import scenarios_dir
from ev_rig.testing import (
    InjectedFault,
    assert_same_run,
    recorded_messages,
    run_sil,
    shared_runs,
    shipped_scenarios,
)

#: The rig's periods (plant.yaml): vehicle period, control tick, switching period, in ns.
TV_NS, TC_NS, TS_NS = 10_000_000, 1_000_000, 50_000


@pytest.fixture(scope='module')
def composed(tmp_path_factory):
    return run_sil(tmp_path_factory.mktemp('composed'), duration_s=0.1)


def test_a_topic_as_arrays_is_what_the_analysis_read(composed):
    """Each contract topic decodes to stamps, names and arrays: the wheels' velocities and
    torques and the left command's parameters equal the messages decoded one by one (the CDR
    reader, not the block decoder topic_arrays shares with the analysis) and the analysis'
    own arrays; the clock ticks at exactly k Tv; /plant/samples has one row per switching
    period k, stamped k Ts."""
    from ev_common.cdr import decode_joint_state
    r, d = composed, composed.data
    messages, _meta = recorded_messages(r.bag)
    wheels = r.topic('/plant/wheels')
    assert wheels.names == ('fl', 'fr', 'rl', 'rr')
    one_by_one = [decode_joint_state(m) for _t, m in messages['/plant/wheels']]
    assert np.array_equal(wheels.t_ns, [x[0] for x in one_by_one])
    assert np.array_equal(wheels.fields['velocity'], [x[4] for x in one_by_one])
    assert np.array_equal(wheels.fields['effort'], [x[5] for x in one_by_one])
    assert np.array_equal(wheels.fields['velocity'], d.wheel_speed)
    cmd = r.topic('/inverter/left/command')
    assert np.array_equal(cmd.fields['position'], [decode_joint_state(m)[3] for _t, m in
                                                   messages['/inverter/left/command']])
    assert np.array_equal(cmd.channel('torque_reference_n_m_front'), d.torque_ref[:, 0])
    clock = r.topic('/clock')
    assert np.array_equal(clock.t_ns, TV_NS * np.arange(clock.t_ns.size))
    samples = r.topic('/plant/samples')
    # t_s is k Ts in float64 (a last-bit rounding from k * 50e-6): the stamp is it in ns
    assert np.array_equal(samples.t_ns, TS_NS * np.arange(100_000_000 // TS_NS))
    assert np.allclose(samples.channel('t_s'), samples.t_ns * 1e-9, rtol=1e-12, atol=0.0)
    ref = r.topic('/differential/wheel_speed_reference')
    assert set(ref.fields) == {'velocity', 'acceleration'}
    with pytest.raises(KeyError, match="no channel 'nope'"):
        wheels.channel('nope', 'velocity')
    with pytest.raises(Exception, match="'/nope' is not a topic of the contract"):
        r.topic('/nope')


def test_a_graph_run_with_the_users_overlays_is_the_composed_run(tmp_path):
    """The user's controller and plant files layered over the rig's reach the graph's nodes as
    they reach the composed runner: the two bags are the same run, message by message, and the
    metadata names the overlays' band and mass (the rest of the rig's files in force)."""
    overlay = tmp_path / 'band.controllers.yaml'
    overlay.write_text(yaml.safe_dump({'/**/inverter_controller': {'ros__parameters': {
        'dtc': {'torque_band_n_m': 0.7}}}}))
    plant = tmp_path / 'heavy.plant.yaml'
    plant.write_text(yaml.safe_dump({'plant': {'ros__parameters': {
        'vehicle': {'mass_kg': 1900.0}}}}))
    fields = {'duration_s': 0.05, 'controller_overlays': str(overlay),
              'plant_overlay': str(plant)}
    g = run_sil(tmp_path / 'g', through='graph', **fields)
    c = run_sil(tmp_path / 'c', **fields)
    assert_same_run(g.bag, c.bag)
    meta = g.data.metadata
    assert meta['rig.inverter_controller']['dtc']['torque_band_n_m'] == 0.7
    assert meta['rig.plant']['vehicle']['mass_kg'] == 1900.0
    assert meta['rig.plant']['sim']['tc_s'] == 1e-3           # plant.yaml's, still in force


def test_a_node_killed_at_a_simulated_time_dies_before_that_message(tmp_path):
    """The differential killed at t = 0.05 s dies before it publishes the reference of the
    period that starts then: the bag holds its references up to 0.04 s, exactly five
    (one per Tv); the plant stops at that step, waiting for the commands the controllers
    cannot make without the reference; the run's metrics are None (an incomplete recording),
    its topics still readable."""
    r = run_sil(tmp_path, through='graph', duration_s=0.3,
                faults=(InjectedFault('differential', 'kill', 0.05),))
    assert r.exit_codes['differential'] == -9, r.exit_codes
    assert r.exit_codes['plant'] == 3, r.exit_codes
    plant_log = (r.logs / 'plant.log').read_text()
    assert 'no input for t = 0.050000 s' in plant_log and '/inverter/left/command' in plant_log
    assert 'injected fault: kill at t = 0.050000 s' in (r.logs / 'differential.log').read_text()
    assert r.metrics is None and r.data is None
    ref = r.topic('/differential/wheel_speed_reference')
    assert np.array_equal(ref.t_ns, TV_NS * np.arange(5))


def test_a_late_message_leaves_the_run_unchanged(tmp_path):
    """A 0.3 s delay of the left controller's command at t = 0.02 s, within the plant's 1 s
    step timeout: the lockstep waits, and the bag is the composed run's, message by message
    (the schedule is simulated, not wall-clock)."""
    g = run_sil(tmp_path / 'g', through='graph', duration_s=0.05,
                faults=(InjectedFault('inverter_controller_left', 'delay', 0.02, 0.3),))
    assert set(g.exit_codes.values()) == {0}, g.exit_codes
    assert 'injected fault: delay at t = 0.020000 s' in \
        (g.logs / 'inverter_controller_left.log').read_text()
    c = run_sil(tmp_path / 'c', duration_s=0.05)
    assert_same_run(g.bag, c.bag)


def test_a_frozen_node_is_named_and_the_run_ends(tmp_path):
    """The driver frozen (SIGSTOP) at t = 0.03 s: the plant names it after its step timeout,
    and the launcher still ends the run (the frozen node continued and stopped: exit 4, it had
    not served its last step)."""
    r = run_sil(tmp_path, through='graph', duration_s=0.3,
                faults=(InjectedFault('driver', 'stop', 0.03),))
    assert r.exit_codes['plant'] == 3 and r.exit_codes['driver'] == 4, r.exit_codes
    assert '/driver (/driver/command)' in (r.logs / 'plant.log').read_text()


def test_a_frozen_plant_is_killed_by_the_launchers_watchdog(tmp_path, capsys):
    """The plant frozen (SIGSTOP) at t = 0.03 s: nothing in the graph can time out on the
    clock itself, so the launcher watches the plant's heartbeat and, 3 s without one here
    (the default is a minute), kills it and stops the run, saying why; the bag is finished
    and marked incomplete, and the run ends within the watchdog's bound (generous: the
    nodes' start and the stop of every process on a loaded machine)."""
    from ev_common.bag import read_metadata, recording_problems
    from ev_rig.graph.launcher import run_graph
    t0 = time.monotonic()
    codes = run_graph('paper_route', None, 0.3, tmp_path / 'g.mcap', tmp_path / 'logs',
                      faults=(InjectedFault('plant', 'stop', 0.03),), stall_timeout_s=3.0)
    assert time.monotonic() - t0 < 90.0
    assert codes['plant'] == -9, codes
    err = capsys.readouterr().err
    assert 'graph: the plant made no progress for' in err and 'killing it' in err, err
    # at its first stamped message from 0.03 s on: the wheels of that tick
    assert 'injected fault: stop at t = 0.030000 s' in (tmp_path / 'logs' / 'plant.log'
                                                         ).read_text()
    problems = recording_problems(read_metadata(tmp_path / 'g.mcap'))
    assert problems and problems[0].startswith('the recording ends at'), problems


def test_the_switching_exchange_runs_the_law_in_the_controller_nodes(tmp_path):
    """exchange='switching': the controllers publish a switch state per switching period
    (Tc/Ts = 20 per tick) and their law's state per tick; tick mode has neither topic."""
    r = run_sil(tmp_path, through='graph', exchange='switching', duration_s=0.02)
    sw = r.topic('/inverter/left/switching')
    assert sw.names == ('s_a', 's_b', 's_c')
    assert sw.t_ns.size >= 20_000_000 // TS_NS
    assert set(np.unique(sw.fields['position'])) <= {0.0, 1.0}
    assert r.topic('/inverter/left/law_state').t_ns.size >= 20
    assert r.metrics is not None


@pytest.mark.parametrize('kwargs, why', [
    ({'exchange': 'switching'}, 'need through="graph"'),
    ({'faults': (InjectedFault('plant', 'kill', 0.0),)}, 'need through="graph"'),
    ({'through': 'graph', 'exchange': 'frame'}, "exchange must be one of"),
    ({'through': 'graph', 'faults': ('kill',)}, 'faults must be InjectedFault values'),
])
def test_bad_arguments_are_named_before_anything_runs(tmp_path, kwargs, why):
    with pytest.raises(ValueError, match=why):
        run_sil(tmp_path, duration_s=0.01, **kwargs)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize('args, why', [
    (('recorder', 'kill', 0.1), 'node must be one of'),
    (('driver', 'crash', 0.1), 'action must be one of'),
    (('driver', 'kill', float('nan')), 'at_s must be a time'),
    (('driver', 'delay', 0.1), 'delay_s must be > 0 s for a delay'),
    (('driver', 'kill', 0.1, 1.0), 'delay_s must be > 0 s for a delay and 0 otherwise'),
])
def test_a_bad_fault_is_named(args, why):
    with pytest.raises(ValueError, match=why):
        InjectedFault(*args)


def test_a_fault_survives_its_encoding():
    f = InjectedFault('inverter_controller_right', 'delay', 0.1 + 0.2, 0.25)
    assert InjectedFault.decode(f.encode()) == f


def test_shared_runs_run_once_for_equal_arguments(tmp_path):
    """Equal arguments, in any order, give the first call's run (one folder); a failing run
    raises its error again for every later caller."""
    run = shared_runs(tmp_path)
    a = run(duration_s=0.02, speed_controller='pi')
    assert run(speed_controller='pi', duration_s=0.02) is a
    assert [p.name for p in tmp_path.iterdir()] == ['run0']
    for _ in range(2):
        with pytest.raises(Exception, match='unknown speed controller'):
            run(duration_s=0.02, speed_controller='nosuch')


def test_the_shipped_scenarios_are_listed_for_parametrisation():
    """Every scenario file the rig ships (not the plant overlays beside them)."""
    files = {p.stem for p in scenarios_dir().glob('*.yaml') if not p.stem.endswith('.plant')}
    assert shipped_scenarios() == sorted(files) and len(files) >= 4


@pytest.mark.parametrize('scenario', shipped_scenarios())
def test_each_shipped_scenario_runs_through_run_sil(tmp_path, scenario):
    r = run_sil(tmp_path, scenario=scenario, duration_s=0.02)
    assert r.data.metadata['rig.scenario']['name'] == scenario


def test_each_xdist_worker_gets_its_own_domain():
    """isolate_dds in the workers of one session (the same base): distinct domains in DDS's
    valid range, discovery on localhost only."""
    probe = ('import os; from ev_rig.testing import isolate_dds; d = isolate_dds(); '
             "print(d, os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])")
    seen = set()
    for worker in ('gw0', 'gw1', 'gw7'):
        env = {'PATH': '/usr/bin:/bin', 'ROS_DOMAIN_ID': '20', 'PYTEST_XDIST_WORKER': worker}
        p = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                           env=env, timeout=60, check=True)
        domain, scope = p.stdout.split()
        assert scope == 'LOCALHOST' and 1 <= int(domain) <= 101
        seen.add(domain)
    assert len(seen) == 3


def test_the_modules_own_example_passes(tmp_path):
    """The example at the head of ev_rig.testing's docstring, run as the test it shows."""
    import textwrap

    import ev_rig.testing
    paragraphs = ev_rig.testing.__doc__.split('\n\n')
    # the indented paragraphs after the first: the import, then the test
    code = [p for p in paragraphs[1:3] if p.startswith('    ')]
    assert len(code) == 2, paragraphs[:3]
    namespace: dict = {}
    exec(textwrap.dedent('\n\n'.join(code)), namespace)   # noqa: S102 - the rig's own docstring
    namespace['test_the_law_keeps_the_speed'](tmp_path)

"""SIL integration tests: the real node processes (ros2_ws/nodes/*.sh) on this machine's DDS
(localhost only, this worker's ROS_DOMAIN_ID, set in tests/conftest.py). Every test starts
its own processes through ev_rig.graph and stops only those."""
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ev_common.bag import read_bag
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve
from ev_rig.graph.launcher import NODES, run_graph
from ev_rig.testing import assert_same_run, recorded_messages
from tests.ev_rig.graph_helpers import spinning_node

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'
WINDOW_S = 0.1


def graph(*args, **kwargs) -> dict[str, int]:
    """run_graph with a plant that waits up to 10 s for a step's commands: these tests compare
    bags, not reaction times, and on a loaded 2-core CI machine (the other test worker
    compiling kernels) a node can stall for over a second; the 1 s default, which makes a dead
    node stop the run about 1 s after, is the fault tests' (test_faults.py)."""
    kwargs.setdefault('step_timeout_s', 10.0)
    return run_graph(*args, **kwargs)


@pytest.fixture(scope='module')
def graph_bag(tmp_path_factory):
    d = tmp_path_factory.mktemp('graph')
    codes = graph('paper_route', None, WINDOW_S, d / 'graph.mcap', d / 'logs')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    return d / 'graph.mcap'


def test_graph_equals_the_composed_runner(graph_bag, tmp_path):
    """Same configuration, same window: the graph's bag holds, topic by topic and message by
    message, the bytes the composed runner records (and the same metadata). The graph may
    also answer the plant's final state (inputs stamped t_N), which the runner never asks."""
    composed = run(resolve(Scenario(duration_s=WINDOW_S)), tmp_path / 'c.mcap',
                   progress=False).bag_path
    assert_same_run(graph_bag, composed)


def test_the_recorder_takes_the_loop_from_the_plants_relay_or_from_its_topics(graph_bag,
                                                                            tmp_path):
    """By default the plant relays the loop's messages (wheels, commands) to the recorder
    once per vehicle period (/plant/exchange); with ``relay=False`` the recorder reads them on
    their topics. Both bags hold the composed runner's messages; what differs is the
    recorder's takes, counted by the node itself (NodeStats): relayed, fewer than one per
    tick (six per-period topics over ten ticks a period); direct, at least the three loop
    messages of every tick."""
    from ev_rig.graph.launcher import node_stats
    codes = graph('paper_route', None, WINDOW_S, tmp_path / 'direct.mcap', tmp_path / 'logs',
                  relay=False)
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(duration_s=WINDOW_S)), tmp_path / 'c.mcap',
                   progress=False).bag_path
    assert_same_run(tmp_path / 'direct.mcap', composed)
    n_ticks = int(round(WINDOW_S / 1e-3))
    relayed = node_stats(graph_bag.parent / 'logs')['recorder'][3]
    direct = node_stats(tmp_path / 'logs')['recorder'][3]
    assert relayed < n_ticks <= direct // 3, (relayed, direct)


def test_a_graph_bag_is_analysed_segment_by_segment_as_a_whole(graph_bag):
    """The recorder writes in arrival order (a period's /plant/state after the ticks' wheels,
    the t_0 state beside them): segments of 13 ms that wait 20 ms for late rows give the
    whole-run analysis' metrics (tests/ev_rig/test_streaming_analysis.py has the tolerance)."""
    from ev_rig.analysis.metrics import analyze_stream
    from tests.ev_rig import whole_run_reference as reference
    from tests.ev_rig.test_streaming_analysis import _assert_same
    streamed, _overview = analyze_stream(graph_bag, segment_s=0.013, hold_s=0.02)
    _assert_same(streamed, reference.analyze(graph_bag)[0])


def test_vehicle_mode_graph_layers_the_overlay_and_keeps_the_recording_profile(tmp_path):
    """Vehicle mechanics: every node reads controllers.yaml plus controllers_vehicle.yaml (two
    --params-file, the later overriding), the recorder writes /plant/samples only in the
    profile's window (whole vehicle periods), and the bag equals the composed runner's with
    the same scenario (whose speed loop, with the overlay's kp, differs from the base file's
    once the reference moves)."""
    window, rec = ((0.02, 0.05),), 'windows'
    codes = graph('paper_route', 'vehicle', WINDOW_S, tmp_path / 'v.mcap', tmp_path / 'l',
                  recording=rec, sample_windows_s=window)
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(mechanics='vehicle', duration_s=WINDOW_S, recording=rec,
                                    sample_windows_s=window)), tmp_path / 'c.mcap',
                   progress=False).bag_path
    g = assert_same_run(tmp_path / 'v.mcap', composed)
    c = recorded_messages(composed)[0]
    # the window [20, 50) ms is the vehicle periods 2, 3 and 4 of 10 ms, stamped at their ends
    assert [t // 1_000_000 for t, _d in g['/plant/samples']] == [30, 40, 50]
    base = run(resolve(Scenario(mechanics='vehicle', duration_s=WINDOW_S, recording=rec,
                                sample_windows_s=window,
                                controllers_file=str(CONFIG / 'controllers.yaml'))),
               tmp_path / 'base.mcap', progress=False).bag_path
    # (tick 15: in the first vehicle period the reference is t_0's, 0, so no loop acts yet)
    left = '/inverter/left/command'
    assert recorded_messages(base)[0][left][15] != c[left][15]


def test_two_graph_runs_are_bit_identical(graph_bag, tmp_path):
    codes = graph('paper_route', None, WINDOW_S, tmp_path / 'again.mcap', tmp_path / 'l')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    a, _ = recorded_messages(graph_bag)
    b, _ = recorded_messages(tmp_path / 'again.mcap')
    n_ticks = int(round(WINDOW_S / 1e-3))
    for topic in a:
        # the answer to the final state (t_N) may or may not make it before the stop
        assert [m for m in a[topic] if m[0] < n_ticks * 1_000_000] == \
            [m for m in b[topic] if m[0] < n_ticks * 1_000_000], topic


@pytest.mark.parametrize('source', ['graph', 'composed'])
def test_replayed_bag_drives_the_differential_alone(source, request, tmp_path):
    """Replay the recorded driver commands (and /clock) of a graph bag and of a composed-runner
    bag into a lone differential node, in lockstep with its output: the replay runs to the
    bag's end, its final clock included (which the multi-rate contract leaves unanswered), with
    exit 0, and every reference the node sends equals the recorded one, byte for byte."""
    from trajectory_msgs.msg import JointTrajectory

    from ev_common.ros import RECORD_QOS, stamp_ns
    from ev_common.topics import DIFFERENTIAL_TOPIC
    if source == 'graph':
        graph_bag = request.getfixturevalue('graph_bag')
    else:
        from ev_rig.compose.runner import run
        from ev_rig.compose.scenario import Scenario, resolve
        graph_bag = run(resolve(Scenario(duration_s=WINDOW_S)), tmp_path / 'composed.mcap',
                        progress=False).bag_path

    recorded = dict(read_bag(graph_bag).topic(DIFFERENTIAL_TOPIC))
    got = {}
    with spinning_node('replay_test_capture') as node:
        node.create_subscription(JointTrajectory, DIFFERENTIAL_TOPIC,
                                 lambda d: got.setdefault(stamp_ns(d), d), RECORD_QOS, raw=True)
        logs = {n: (tmp_path / f'{n}.log').open('w') for n in ('differential', 'replay')}
        ed = subprocess.Popen(['bash', str(NODES / 'differential.sh')],
                              stdout=logs['differential'], stderr=subprocess.STDOUT,
                              start_new_session=True)
        try:
            rp = subprocess.run(['bash', str(NODES / 'replay.sh'), '-p', f'bag:={graph_bag}',
                                 '-p', 'topics:=[/driver/command, /clock]',
                                 '-p', f'await_topic:={DIFFERENTIAL_TOPIC}'],
                                stdout=logs['replay'], stderr=subprocess.STDOUT, timeout=120)
            assert rp.returncode == 0, (tmp_path / 'replay.log').read_text()
            # the capture may match the differential late (discovery, on a loaded machine):
            # its transient-local history then arrives after the replay is done, so wait for
            # it rather than a fixed time
            deadline = time.monotonic() + 15
            while not set(recorded) <= set(got) and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            os.killpg(ed.pid, signal.SIGINT)
            ed.wait(timeout=20)
    # one reference per vehicle period of 10 ms
    assert len(recorded) >= int(round(WINDOW_S / 1e-2))
    assert {t: got[t] for t in recorded} == recorded


def test_switching_mode_equals_tick_mode(graph_bag, tmp_path):
    """Switching exchange mode (one exchange per 50 us period, the controllers run the laws on
    the plant's measurement) against tick mode (the plant hosts the laws): every tick topic is
    bit-identical. The law is the same compiled function on the same float64 measurement, in
    the same order, so nothing can differ; the test proves the graph keeps it so."""
    window = 0.02
    codes = graph('paper_route', None, window, tmp_path / 'sw.mcap', tmp_path / 'logs',
                  exchange='switching')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    sw, _ = recorded_messages(tmp_path / 'sw.mcap')
    tick, _ = recorded_messages(graph_bag)
    end = int(round(window / 1e-3)) * 1_000_000
    for topic, msgs in tick.items():
        assert [m for m in sw[topic] if m[0] < end] == [m for m in msgs if m[0] < end], topic
    periods = int(round(window / 5e-5))
    assert len(sw['/inverter/left/switching']) == periods


@pytest.mark.parametrize('script', sorted(p.name for p in NODES.glob('*.sh')
                                          if not p.name.startswith('_')))
def test_every_node_script_keeps_dds_on_this_machine(script):
    """Each node script sources the rig environment: localhost-only discovery and a domain."""
    text = (NODES / script).read_text()
    assert '_common.sh' in text
    out = subprocess.run(['bash', '-c', f'source {NODES / "_common.sh"}; '
                          'echo "$ROS_AUTOMATIC_DISCOVERY_RANGE $ROS_DOMAIN_ID"'],
                         capture_output=True, text=True, env={'PATH': os.environ['PATH'],
                                                              'HOME': os.environ['HOME']})
    rng, domain = out.stdout.split()
    assert rng == 'LOCALHOST' and 0 <= int(domain) <= 232


def test_graph_equals_composed_in_vehicle_mode_on_a_cycle(tmp_path):
    """The scenario options reach every node: a drive cycle (driver parameter) in vehicle
    mechanics (a plant parameter override) gives the composed runner's bytes too."""
    window = 0.05
    codes = graph('wltc_class3b', 'vehicle', window, tmp_path / 'g.mcap', tmp_path / 'l')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(route='wltc_class3b', mechanics='vehicle',
                                    duration_s=window)), tmp_path / 'c.mcap',
                   progress=False).bag_path
    assert_same_run(tmp_path / 'g.mcap', composed)


@pytest.mark.parametrize('exchange', ['tick', 'switching'])
def test_intelligent_controllers_through_the_graph(tmp_path, exchange):
    """DTFC with the fuzzy speed controller, chosen by node parameter: the graph in tick mode
    (the plant hosts the fuzzy law with its table, checked by CRC) and in switching mode (the
    controllers run it) gives the composed runner's bytes on every tick topic."""
    window = 0.02
    codes = graph('paper_route', None, window, tmp_path / 'g.mcap', tmp_path / 'l',
                  exchange=exchange, torque_controller='dtfc', speed_controller='fl')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(duration_s=window, torque_controller='dtfc',
                                    speed_controller='fl')), tmp_path / 'c.mcap',
                   progress=False).bag_path
    g, g_meta = recorded_messages(tmp_path / 'g.mcap')
    c, c_meta = recorded_messages(composed)
    assert g_meta == c_meta
    end = int(round(window / 1e-3)) * 1_000_000
    for topic in c:
        assert [m for m in g[topic] if m[0] < end] == [m for m in c[topic] if m[0] < end], topic


def test_driver_previews_one_vehicle_period_and_repeats_a_repeated_step(tmp_path):
    """At a vehicle period Tv of 10 ms the driver answers clock t_0 with the commands for t_0
    and Tv, each later clock t_j with t_j + Tv only, and a repeated clock (the plant re-sending
    a step whose inputs are missing) with both of that step's commands again; every command is
    the driver core's for its stamp."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from ev_common import messages
    from ev_common.cdr import encode_clock
    from ev_common.ros import LOOP_QOS, PUBLISH_QOS, stamp_ns
    from ev_common.topics import CLOCK_TOPIC, DRIVER_TOPIC
    from ev_driver.driver import Driver
    from ev_driver.profiles import load_profile

    got = []
    expected = []
    with spinning_node('driver_preview_test') as node:
        node.create_subscription(JointState, DRIVER_TOPIC, lambda d: got.append(d), LOOP_QOS,
                                 raw=True)
        pub = node.create_publisher(Clock, CLOCK_TOPIC, PUBLISH_QOS)
        log = (tmp_path / 'driver.log').open('w')
        drv = subprocess.Popen(['bash', str(NODES / 'driver.sh'), '-p', 'tv_s:=0.01'],
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            deadline = time.monotonic() + 60
            while (pub.get_subscription_count() < 1
                   or node.count_publishers(DRIVER_TOPIC) < 1) and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)
            for t_ms, answers in ((0, (0, 10)), (10, (20,)), (10, (10, 20)), (20, (30,))):
                n = len(got)
                pub.publish(encode_clock(t_ms * 1_000_000))
                expected += answers
                end = time.monotonic() + 10
                while len(got) < n + len(answers) and time.monotonic() < end:
                    time.sleep(0.01)
        finally:
            os.killpg(drv.pid, signal.SIGINT)
            drv.wait(timeout=20)
    assert [stamp_ns(d) // 1_000_000 for d in got] == expected
    core, enc = Driver(load_profile('paper_route'), 0.01), messages.driver_encoder()
    assert all(d == enc.encode(stamp_ns(d), core.command(stamp_ns(d) * 1e-9)) for d in got)


def test_completeness_names_a_gap_and_accepts_the_drivers_preview():
    """The recorder's check on stamps alone, each topic against its schedule: a complete record
    of 6 ticks of 1 ms in vehicle periods of 2 ms passes with the inputs ending at the last
    step, the next (the graph answered the final output) or (a run that stopped early) the
    driver's preview one further; a missing command or driver command names its topic and
    first missing stamp, in one problem each (the fault test splits on '; ')."""
    from ev_common.topics import SCHEDULES, TOPICS
    from ev_rig.graph.recorder_node import completeness
    ms = 1_000_000
    n_ticks, m = 6, 2

    def record(extra):
        # (first step, last step, step in ticks) of each schedule in a complete run
        runs = {'vehicle_input': (0, n_ticks // m - 1 + extra, m),
                'vehicle_output': (1, n_ticks // m, m), 'vehicle_state': (0, n_ticks // m, m),
                'tick_input': (0, n_ticks - 1 + extra, 1), 'tick_output': (1, n_ticks, 1),
                'tick_state': (0, n_ticks, 1), 'switching': (0, -1, 1)}
        assert runs.keys() == set(SCHEDULES)
        return {t.name: [k * step * ms for k in range(a, b + 1)]
                for t in TOPICS for a, b, step in [runs[t.schedule]]}
    for extra in (0, 1, 2):
        assert completeness(record(extra), ms, m * ms, n_ticks) == []
    st = record(1)
    st['/inverter/left/command'].remove(1 * ms)
    st['/driver/command'].remove(2 * ms)
    problems = completeness(st, ms, m * ms, n_ticks)
    assert problems == [
        '/driver/command: 3 of 4 vehicle periods (first missing at 0.002000 s)',
        '/inverter/left/command: 6 of 7 ticks (first missing at 0.001000 s)']
    assert completeness(record(0), ms, m * ms, 8)[0].startswith(
        'the recording ends at t = 0.006000 s')


HOT_RL = os.pathsep.join(str(p) for p in (CONFIG / 'plant.yaml',
                                          CONFIG / 'scenarios' / 'hot_rl_motor.plant.yaml'))


def test_graph_equals_composed_with_two_different_motors(tmp_path):
    """Scenario a (the hot rl motor, layered plant files) through the graph: the plant node
    gets both files (--params-file twice) and its bag equals the composed runner's."""
    codes = graph('paper_route', 'motor_only', WINDOW_S, tmp_path / 'g.mcap',
                  tmp_path / 'logs', plant_params=HOT_RL, name='hot_rl_motor')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(route='paper_route', mechanics='motor_only',
                                    duration_s=WINDOW_S, plant_params_file=HOT_RL,
                                    name='hot_rl_motor')),
                   tmp_path / 'c.mcap', progress=False).bag_path
    assert_same_run(tmp_path / 'g.mcap', composed)
    assert yaml.safe_load(read_bag(composed).metadata['rig.plant']['yaml'])['wheels']['rl'][
        'motor']['r_r_ohm'] == 0.28665


def _switching_equals_composed(tmp_path, route, window, plant_params=None,
                               controller_params=None, **selection) -> Path:
    """The graph in switching exchange mode and the composed runner (tick mode) on the same
    scenario in motor_only mechanics: both bags' metadata and every tick topic equal, bit for
    bit. ``selection``: torque_controller / master_strategy. Returns the composed bag."""
    codes = graph(route, 'motor_only', window, tmp_path / 'sw.mcap', tmp_path / 'logs',
                  plant_params=plant_params, controller_params=controller_params,
                  exchange='switching', **selection)
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    composed = run(resolve(Scenario(route=route, mechanics='motor_only', duration_s=window,
                                    plant_params_file=plant_params,
                                    controllers_file=controller_params, **selection)),
                   tmp_path / 'c.mcap', progress=False).bag_path
    sw, sw_meta = recorded_messages(tmp_path / 'sw.mcap')
    tick, tick_meta = recorded_messages(composed)
    assert sw_meta == tick_meta
    for topic, msgs in tick.items():
        assert sw[topic][:len(msgs)] == msgs, topic
    return composed


@pytest.mark.parametrize('strategy', ['vmsc', 'fixed_front', 'fixed_rear', 'mean', 'max_flux'])
def test_switching_mode_equals_tick_mode_for_each_master_strategy(tmp_path, strategy):
    """Each master strategy, with two different motors on the left inverter: the controllers
    run the law per switching period on the plant's measurement (switching exchange mode),
    and every tick topic equals the composed runner's (tick mode, the plant hosts the law),
    bit for bit. The window is one where the two motors differ (their torques part while the
    fields build up)."""
    from ev_rig.analysis.metrics import load_run
    composed = _switching_equals_composed(tmp_path, 'paper_route', 0.02, plant_params=HOT_RL,
                                          master_strategy=strategy)
    d = load_run(composed)
    assert np.max(np.abs(d.sample('torque_n_m_fl') - d.sample('torque_n_m_rl'))) > 0.1
    assert d.metadata['rig.inverter_controller']['dtc']['master_strategy'] == strategy


DEAD_TIME = os.pathsep.join(str(CONFIG / f) for f in (
    'plant.yaml', 'inverter_losses.plant.yaml', 'dead_time.plant.yaml'))


def test_switching_mode_equals_tick_mode_with_dead_time_and_device_losses(tmp_path):
    """The lossy inverters with their 2 us dead time: the controllers' laws per switching
    period (switching exchange mode) give the plant node every tick topic of the composed
    runner (tick mode), bit for bit; the blanking follows each commutation the same way
    whichever process chose the vector."""
    composed = _switching_equals_composed(tmp_path, 'paper_route', 0.02, plant_params=DEAD_TIME)
    plant = yaml.safe_load(read_bag(composed).metadata['rig.plant']['yaml'])
    assert plant['inverter']['dead_time_s'] == 2.0e-06


def test_switching_mode_equals_tick_mode_with_a_sample_delay(tmp_path):
    """The laws acting on the samples of the period before (controllers_sample_delay.yaml):
    the controller process and the plant-hosted law keep the delayed samples in the law's own
    state, so every tick topic of the graph in switching mode equals the composed runner's."""
    composed = _switching_equals_composed(
        tmp_path, 'paper_route', 0.02, controller_params=os.pathsep.join(
            str(CONFIG / f) for f in ('controllers.yaml', 'controllers_sample_delay.yaml')))
    from ev_rig.analysis.metrics import load_run
    assert load_run(composed).metadata['rig.inverter_controller']['dtc'][
        'sample_delay_periods'] == 1


def test_switching_mode_equals_tick_mode_with_the_current_limit_and_derating(tmp_path):
    """The current limit (controllers_current_limit.yaml) with a derating that acts from the
    start (from 20 C over 100 K: the winding's 25 C gives a factor 0.95) and the sample delay:
    the winding temperatures reach the controllers in their measurement, the override's
    two-period prediction runs on the law's own state in either process, and every tick topic
    of the graph in switching mode equals the composed runner's. The window covers the
    magnetising start, where the limit overrides vectors."""
    derate = tmp_path / 'derate.yaml'
    derate.write_text('/**/inverter_controller:\n  ros__parameters:\n    dtc:\n'
                      '      winding_derating_start_degc: 20.0\n'
                      '      winding_derating_span_k: 100.0\n')
    composed = _switching_equals_composed(
        tmp_path, 'paper_route', 0.04, controller_params=os.pathsep.join(
            [*(str(CONFIG / f) for f in ('controllers.yaml', 'controllers_current_limit.yaml',
                                         'controllers_sample_delay.yaml')), str(derate)]))
    from ev_rig.analysis.metrics import load_run
    law = load_run(composed).law_state['left']
    assert law['current_overrides'][-1] > 0
    assert 0.9 < law['derating_front'][-1] < 1.0


def test_paced_mode_follows_the_wall_clock_and_reports_overruns(tmp_path):
    """--real-time: the plant's stepping takes at least the simulated time (each tick's state
    goes out no earlier than its due time; a lower bound, the point of pacing, not a speed
    figure), the bag is complete, and its rig.pacing metadata says the run was paced, with the
    overrun count of the last /plant/state (the summary line of the plant's log agrees)."""
    import re

    from ev_rig.analysis.metrics import load_run
    from ev_rig.graph.launcher import stepping_time
    duration = 0.5
    codes = graph('paper_route', None, duration, tmp_path / 'rt.mcap', tmp_path / 'l',
                  real_time=True)
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    n, wall = stepping_time(codes, tmp_path / 'l')
    assert n == round(duration / 1e-3)
    # the plant's clock starts before its pacer's, and logs to the millisecond
    assert wall >= duration - 1e-3
    d = load_run(tmp_path / 'rt.mcap')
    pacing = d.metadata['rig.pacing']
    assert pacing['real_time'] is True and pacing['ticks'] == n
    assert pacing['overruns'] == int(d.state['pacing_overruns'][-1])
    log = (tmp_path / 'l' / 'plant.log').read_text()
    m = re.search(r'paced at real time: (\d+) of (\d+) ticks overran', log)
    assert m and int(m.group(1)) == pacing['overruns'] and int(m.group(2)) == n
    # the lateness figures, as cyclictest gives them: ordered quantiles, the log's to the
    # microsecond, a histogram over every tick
    late = pacing['lateness_ms']
    assert 0.0 <= late['p50_ms'] <= late['p99_ms'] <= late['p999_ms'] <= late['max_ms']
    m = re.search(r'lateness p50 ([\d.]+) ms, p99 ([\d.]+) ms, p99.9 ([\d.]+) ms, '
                  r'max ([\d.]+) ms', log)
    assert m and [float(x) for x in m.groups()] == pytest.approx(
        [late[k] for k in ('p50_ms', 'p99_ms', 'p999_ms', 'max_ms')], abs=5e-4)
    report = json.loads((tmp_path / 'l' / 'pacing.json').read_text())
    assert sum(report['histogram_counts']) == n
    from ev_rig.analysis.plots import plot_lateness
    assert plot_lateness(report, tmp_path / 'lateness.png').stat().st_size > 10_000


STEP_AND_TURN = """name: step_and_turn
description: 0 -> 20 km/h in 0.1 s, then a step to 30 km/h with 7 degrees of steering
phases:
  - {name: start, t_end_s: 0.1, speed_km_per_h: 20.0, speed_ramp_s: 0.1,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: step and turn, t_end_s: 0.25, speed_km_per_h: 30.0, speed_ramp_s: 0.0,
     steering_angle_deg: 7.0, grade_percent: 0.0, surface: default}
"""


@pytest.mark.parametrize('torque,flux', [('dtc', 'rated'), ('dtfc', 'rated'),
                                         ('dtnc', 'loss_minimising')])
def test_switching_mode_equals_tick_mode_over_a_step_and_a_turn(tmp_path, torque, flux):
    """0.25 s with a reference step and a steering change at 0.1 s (the differential then
    gives the two sides different references), each torque controller (DTNC with the
    loss-minimising flux strategy, whose reference the controller moves every tick): the
    controllers running the law per switching period (switching exchange mode) give the
    composed runner's bytes (tick mode, the plant hosts the law) on every tick topic."""
    route = tmp_path / 'step_and_turn.yaml'
    route.write_text(STEP_AND_TURN)
    controllers = None
    if flux != 'rated':
        controllers = os.pathsep.join(str(CONFIG / f) for f in (
            'controllers.yaml', 'controllers_loss_min_flux.yaml'))
    composed = _switching_equals_composed(tmp_path, str(route), 0.25,
                                          controller_params=controllers,
                                          torque_controller=torque)
    from ev_rig.analysis.metrics import load_run
    d = load_run(composed)
    after = d.t_cmd >= 0.1
    # the window holds what it claims: the sides' references part after the turn
    assert np.min(np.abs(d.wheel_ref[after, 0] - d.wheel_ref[after, 1])) > 0.1
    if flux != 'rated':     # the strategy moves the flux reference inside the window
        assert np.ptp(d.flux_ref[:, 0]) > 0.01


def test_a_wltc_slice_through_the_graph_equals_the_composed_runner(tmp_path):
    """10 s of WLTC class 3b in vehicle mechanics with the windows recording profile, every
    node its own process (the whole cycle's configuration, benchmarks/wltc_graph.py, cut to
    CI size): the run exits 0, the recorder's completeness check passes and says so, every
    node reports its CPU and memory at exit, and every topic of the graph's bag holds exactly
    the composed runner's messages on the same contract (order-free digests; the graph may also
    answer the final output, inputs stamped t_N)."""
    from ev_common.bag import topic_digests
    from ev_common.topics import TOPICS
    from ev_rig.graph.launcher import NODE_LOGS, node_stats
    duration = 10.0
    codes = graph('wltc_class3b', 'vehicle', duration, tmp_path / 'g.mcap', tmp_path / 'l',
                  recording='windows')
    assert set(codes.values()) == {0}, codes
    rec = (tmp_path / 'l' / 'recorder.log').read_text()
    assert f'complete, {int(duration * 1000)} ticks' in rec, rec
    assert set(node_stats(tmp_path / 'l')) == set(NODE_LOGS)
    composed = run(resolve(Scenario(route='wltc_class3b', mechanics='vehicle',
                                    duration_s=duration, recording='windows')),
                   tmp_path / 'c.mcap', progress=False).bag_path
    t_end = int(duration * 1e9)
    # the graph may answer the final output (inputs stamped t_N)
    inputs = {t.name: t_end for t in TOPICS if t.schedule.endswith('_input')}
    digests = topic_digests(tmp_path / 'g.mcap', inputs)
    assert digests == topic_digests(composed)
    # per tick the loop's topics, per 10 ms period the vehicle-rate ones (and t_0's)
    assert digests['/plant/wheels'][0] == 10001 and digests['/plant/state'][0] == 1001

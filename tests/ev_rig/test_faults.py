"""Fault injection: every fault class the rig must survive, on its real processes.

Each test starts the graph's own node processes (ros2_ws/nodes/*.sh, through the launcher or
``ev_rig.graph.launcher.run_graph``) on this worker's DDS domain, injects one fault (bad input,
a node killed by a signal, a slow or dead recorder, a NaN, a killed or signalled launcher, two
runs at once) and asserts what the rig does: the exit codes, the message that names the fault,
what is on disk (a bag marked complete only when it is, a partial recording said to be one), and
that nothing of the run outlives it (no process with its RIG_LAUNCHER_PID, no /dev/shm file of
its nodes). The README's fault table lists which test shows which behaviour. Runs are short (the
route's first seconds) so the module stays within a few minutes of CI.
"""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from ev_common import shm
from ev_common.bag import read_bag, recording_problems
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve
from ev_rig.graph.launcher import NODES, run_graph
from ev_rig.graph.recorder_node import completeness
from ev_rig.testing import assert_same_run
from tests.ev_rig.graph_helpers import (
    node_pid,
    run_pids,
    spinning_node,
    stepping_launcher,
)

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'
TC_NS = 1_000_000
TV_NS = 10_000_000


def assert_report_is_the_bags(bag: Path, n_ticks: int) -> list[str]:
    """The recorder's completeness report (the bag's rig.recording) is what the bag holds:
    the same check, run again on the stamps of the messages actually in the file, gives the
    same problems, and the time the report says the recording ends at is the last
    /plant/wheels in the bag. Returns the problems."""
    recorded = read_bag(bag)
    problems = recording_problems(recorded.metadata)
    stamps = {topic: [t for t, _d in msgs] for topic, msgs in recorded.messages.items()}
    assert completeness(stamps, TC_NS, TV_NS, n_ticks) == problems
    last_wheels_s = max(stamps['/plant/wheels']) * 1e-9
    ends = [p for p in problems if p.startswith('the recording ends at')]
    assert not ends or ends[0].startswith(f'the recording ends at t = {last_wheels_s:.6f} s')
    return problems


#: How soon after a node is killed the plant must have stopped (s): its 1 s step timeout, up to
#: 0.5 s for the recorder to acknowledge the per-period topics before the plant exits on the
#: fault (ev_plant.plant_node: it logs the fault after that), plus 2 s for the scheduling delays
#: of a loaded 2-core CI machine (the other test worker compiling kernels: a 1 s stall of every
#: node at once was seen; 3.01 s once, with the bound at 3.0 s before the acknowledgement wait
#: was counted). Unloaded it stops about 1 s after the kill (docs/faults.md).
STOP_BOUND_S = 3.5


def assert_nothing_of_the_run_is_left(launcher_pid: int, run_files: set[str],
                                      before: set[str]) -> None:
    """No process of the run is alive, and none of the shared-memory files its nodes created
    (mapped by them, not there ``before`` the run) is left unless another process (a
    concurrent test's run) uses it. (Fast DDS's port files are shared by every participant on
    the machine; one that was there before the run is not the run's.)"""
    deadline = time.monotonic() + 15
    while run_pids(launcher_pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert run_pids(launcher_pid) == []
    ended = time.time()
    time.sleep(0.5)     # let a concurrent run's file (below) show its later time
    left = {f for f in run_files - before if (shm.SHM / f).exists()}
    # a port file (fastrtps_port7000..) is shared by every participant on the machine, in
    # every domain: one that a concurrent test's run created again after this run ended (its
    # change time is later) is that run's, not a leftover of this one
    left = {f for f in left if not _changed_after(shm.SHM / f, ended)}
    assert left - shm.files_in_use() == set(), sorted(left)


def _changed_after(path: Path, t: float) -> bool:
    try:
        return path.stat().st_ctime > t
    except FileNotFoundError:
        return True         # gone meanwhile: not left


# --- bad input -------------------------------------------------------------------------------

@pytest.mark.parametrize('args,named', [
    (['--route', 'nonexistent_route'], "unknown route or cycle 'nonexistent_route'"),
    (['--duration', '-1'], 'duration_s must be > 0'),
    (['--plant-params', '/nonexistent/plant.yaml'], '/nonexistent/plant.yaml'),
    (['--controller-params', '/etc/hostname'], '/etc/hostname'),
    (['--scenario', 'nosuch'], "unknown scenario 'nosuch'"),
    (['--out', '/proc/nonexistent/g.mcap'], '/proc/nonexistent'),
    (['--plant-params', str(CONFIG / 'controllers_loss_min_flux.yaml')],
     'it would not be applied'),
    (['--route', '/bin/true.csv'], '/bin/true.csv'),
])
def test_launcher_names_bad_input_in_one_line(tmp_path, args, named):
    """The graph launcher checks every file and value before it starts a node: one line that
    names the problem, exit code 2, no traceback (as the composed runner)."""
    out = [] if '--out' in args else ['--out', str(tmp_path / 'g.mcap')]
    p = subprocess.run([sys.executable, '-m', 'ev_rig.graph', *args, *out, '--no-analyze'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: ') and named in lines[0], p.stderr
    assert 'Traceback' not in p.stderr and not (tmp_path / 'g.logs').exists()


@pytest.mark.parametrize('entry', ['ev_rig.run', 'ev_rig.compare', 'ev_rig.wltp',
                                   'ev_rig.graph'])
def test_every_entry_point_names_a_bad_file_before_it_runs(tmp_path, entry):
    """The runner, both studies and the launcher check every run's files before the first
    run: a plant file that is not text is one ``error:`` line naming it, exit 2, nothing
    written (a study used to fail in its first child run with a traceback)."""
    bad = tmp_path / 'plant.yaml'
    # an ELF-like header, then every byte value: 0x80, at 8 + 128, is the first that is not
    # UTF-8 (the bytes before it are ASCII)
    bad.write_bytes(b'\x7fELF\x02\x01\x01\x00' + bytes(range(256)))
    p = subprocess.run([sys.executable, '-m', entry, '--plant-params', str(bad), '--out',
                        str(tmp_path / 'out')], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip().splitlines() == [
        f'error: {bad}: not a text file (not UTF-8 at byte 136); expected YAML'], p.stderr
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').rglob('*.mcap'))


def _plant_file(edit):
    def make(path: Path) -> None:
        doc = yaml.safe_load((CONFIG / 'plant.yaml').read_text())
        edit(doc)
        path.write_text(yaml.safe_dump(doc))
    return make


def _set(doc, keys, value):
    for k in keys[:-1]:
        doc = doc[k]
    doc[keys[-1]] = value


#: Bad plant files: how each is made, and what names its problem.
BAD_PLANT_FILES = {
    'wrong key': (_plant_file(lambda d: _set(d, ['plant', 'ros__parameters', 'battery',
                                                 'capacity_amp_h'], 60.0)),
                  'unknown parameter battery.capacity_amp_h'),
    'section of another node': (
        _plant_file(lambda d: d.update(driver={'ros__parameters': {'route': 'wltc_class3b'}})),
        "section 'driver' configures no node that reads plant parameters"),
    'misspelt node': (_plant_file(lambda d: d.update(plnat=d.pop('plant'))),
                      'configures none of plant'),
    'no parameters mapping': (lambda p: p.write_text('plant:\n  ros__parameters: 3\n'),
                              'plant.ros__parameters must be a mapping'),
    'not YAML': (lambda p: p.write_text('plant:\n  ros__parameters: [1,\n'),
                 'not valid YAML'),
    'not text': (lambda p: p.write_bytes(Path(sys.executable).read_bytes()[:4096]),
                 'not a text file'),
}


@pytest.mark.parametrize('case', sorted(BAD_PLANT_FILES))
def test_a_bad_plant_file_is_named_by_the_launcher_and_by_the_node(tmp_path, case):
    """The same bad file, given to the launcher and straight to the plant's node script: both
    answer with one ``error:`` line that names the file and the problem, exit 2, no
    traceback (the node checks its --params-file before ROS parses it, since ROS ignores a
    section of another node without a word and reports its own parse errors as an
    exception)."""
    make, named = BAD_PLANT_FILES[case]
    bad = tmp_path / 'plant.yaml'
    make(bad)
    launcher = subprocess.run(
        [sys.executable, '-m', 'ev_rig.graph', '--plant-params', str(bad), '--out',
         str(tmp_path / 'g.mcap'), '--no-analyze'], capture_output=True, text=True, timeout=60)
    node = subprocess.run(['bash', str(NODES / 'plant.sh')], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ, RIG_PLANT_PARAMS=str(bad)))
    for p in (launcher, node):
        assert p.returncode == 2, p.stderr
        errors = [x for x in p.stderr.splitlines() if x.startswith('error: ')]
        assert len(errors) == 1 and named in errors[0] and str(bad) in errors[0], p.stderr
        assert 'Traceback' not in p.stderr


def test_a_key_in_another_nodes_section_is_named(tmp_path):
    """An inverter controller's key (its speed PI) written into the differential's section of
    a controllers overlay: the launcher and the differential's node script both name it, as
    a key the differential does not have (where it is, and which keys are valid there)."""
    overlay = tmp_path / 'overlay.yaml'
    overlay.write_text('differential:\n  ros__parameters:\n    speed_pi:\n'
                       '      kp_n_m_s_per_rad: 50.0\n')
    files = os.pathsep.join([str(CONFIG / 'controllers.yaml'), str(overlay)])
    launcher = subprocess.run(
        [sys.executable, '-m', 'ev_rig.graph', '--controller-params', files, '--out',
         str(tmp_path / 'g.mcap'), '--no-analyze'], capture_output=True, text=True, timeout=60)
    node = subprocess.run(['bash', str(NODES / 'differential.sh')], capture_output=True,
                          text=True, timeout=60, env=dict(os.environ, RIG_CONTROLLER_PARAMS=files))
    for p in (launcher, node):
        assert p.returncode == 2, p.stderr
        assert 'unknown parameter speed_pi for DifferentialParams' in p.stderr, p.stderr
        assert 'Traceback' not in p.stderr


# --- a node dies -----------------------------------------------------------------------------

def test_killing_a_controller_stops_the_plant_naming_it(tmp_path):
    """SIGKILL the left inverter controller mid-run: the plant stops within STOP_BOUND_S with
    an error that names the node, the bag up to then is complete and readable, its
    completeness report is what the file holds, and no shared-memory file of the run is left
    in /dev/shm."""
    killed = {}

    def kill(procs):
        # well past the first step, which may wait for late DDS matches: 1 s was once not
        # enough on a loaded CI machine (the plant had done one tick). The 30 s run lasts
        # about a minute at the graph's speed, so 3 s is still mid-run
        time.sleep(3.0)
        os.killpg(procs['inverter_controller_left'].pid, signal.SIGKILL)
        killed['wall'] = time.time()

    bag = tmp_path / 'fault.mcap'
    before = shm.fastdds_files()
    codes = run_graph('paper_route', None, 30.0, bag, tmp_path / 'logs', on_running=kill)
    # the killed node could not remove its Fast DDS shared-memory files; the launcher did
    assert shm.stale_since(before) == set()
    log = (tmp_path / 'logs' / 'plant.log').read_text()
    assert codes['plant'] == 3, log
    assert '/left/inverter_controller (/inverter/left/command)' in log
    # the plant logs the fault after its 1 s step timeout; the log file's mtime is when it
    # wrote it (the stop of the other nodes comes later), so that is "the plant stopped"
    stopped_wall = (tmp_path / 'logs' / 'plant.log').stat().st_mtime
    assert stopped_wall - killed['wall'] < STOP_BOUND_S
    # the recorder closes a readable bag and says the run ended early. Only the killed node's
    # topic may have a gap: what it had sent to the plant but not yet to the (slower)
    # recorder died with its process, and the recorder says so rather than hiding it
    rec_log = (tmp_path / 'logs' / 'recorder.log').read_text()
    assert codes['recorder'] == 3 and 'the recording ends at' in rec_log
    problems = assert_report_is_the_bags(bag, 30_000)
    assert '; '.join(problems) in rec_log
    gaps = [p for p in problems if 'first missing' in p]
    assert all(p.startswith('/inverter/left/command') for p in gaps), gaps
    ticks = len(read_bag(bag).topic('/clock'))
    assert 2 < ticks < 3000     # it stopped mid-run (one clock per 10 ms vehicle period)
    # the nodes that were stopped before the run's end say so, with how far they got
    for name in ('driver', 'differential', 'inverter_controller_right'):
        assert codes[name] == 4, (name, codes)
        assert "stopped before the run's end: having served t = " in \
            (tmp_path / 'logs' / f'{name}.log').read_text()


@pytest.mark.parametrize('node', ['driver', 'differential', 'plant', 'recorder'])
def test_any_node_killed_stops_the_run_and_the_launcher_names_it(tmp_path, node):
    """kill -9 of one node, mid-run, through the launcher as a user starts it: the run stops
    within STOP_BOUND_S (the plant stops stepping: it times out on the silent node, or is
    stopped by the launcher when the recorder dies, which the plant does not wait for); the
    launcher exits 1 and names the node and its exit status, and says how far the run got
    (the plant's own line); every other node that had not finished exits non-zero; the
    recording is marked incomplete, or, where the recorder died, said to be partial with the
    command that recovers it; nothing of the run is left."""
    bag = tmp_path / 'g.mcap'
    with stepping_launcher(tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True) as launcher:
        time.sleep(2.0)
        files = launcher.run_files()
        os.kill(node_pid(launcher.pid, node), signal.SIGKILL)
        killed_wall = time.time()
        _out, err = launcher.communicate(timeout=120)
    assert launcher.returncode == 1, err
    assert 'Traceback' not in err
    assert f'graph: {node} failed (exit -9 (SIGKILL))' in err, err
    plant_log = tmp_path / 'g.logs' / 'plant.log'
    if node != 'plant':
        # when the plant stopped stepping: its last log line (the fault, or the stop)
        assert plant_log.stat().st_mtime - killed_wall < STOP_BOUND_S, plant_log.read_text()
        assert ("graph: plant was stopped before the run's end: " in err
                or 'graph: plant failed (exit 3)' in err), err
    partial = bag.with_name(bag.name + '.partial')
    if node == 'recorder':
        assert 'graph: the recorder died (exit -9 (SIGKILL)); stopping the run' in err
        assert f'the recording is partial: no bag was finished; {partial} holds' in err
        assert f'python -m ev_rig.analyze --salvage {partial}' in err
        assert not bag.exists()
    else:
        assert not partial.exists() and 'graph: recorder failed (exit 3)' in err, err
        problems = assert_report_is_the_bags(bag, 60_000)
        assert problems[0].startswith('the recording ends at'), (problems, err)
        assert f'{bag}: the recording is incomplete' in err, err
    assert_nothing_of_the_run_is_left(launcher.pid, files, launcher.shm_before)


def test_slow_recorder_is_detected_not_short(tmp_path):
    """A recorder that cannot keep up (30 ms per message) is stopped at the end of the run
    with data still unwritten: it reports the recording as incomplete (exit 3) instead of
    leaving a short bag that looks complete, and its report is what the bag holds."""
    codes = run_graph('paper_route', None, 0.2, tmp_path / 'slow.mcap', tmp_path / 'logs',
                      recorder_delay_s=0.03)
    log = (tmp_path / 'logs' / 'recorder.log').read_text()
    assert codes['plant'] == 0
    assert codes['recorder'] == 3, log
    assert 'incomplete' in log and 'the recording ends at' in log
    # the bag left behind says so itself: the analysis refuses it, naming what is missing,
    # unless asked to take it (then it warns with the same words)
    problems = assert_report_is_the_bags(tmp_path / 'slow.mcap', 200)
    assert problems and problems[0].startswith('the recording ends at')
    cmd = [sys.executable, '-m', 'ev_rig.analyze', str(tmp_path / 'slow.mcap'), '--no-plots']
    refused = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and 'the recording is incomplete' in refused.stderr
    assert problems[0] in refused.stderr and 'Traceback' not in refused.stderr
    taken = subprocess.run(cmd + ['--accept-incomplete'], capture_output=True, text=True,
                           timeout=120)
    assert 'warning' in taken.stderr and problems[0] in taken.stderr


def test_a_relay_of_a_foreign_topic_stops_the_recorder_naming_it(tmp_path):
    """A /plant/exchange (here from this test process) that carries a message of a topic the
    plant does not relay: the recorder stops with an error that names the topic (exit 3),
    instead of writing a channel the contract does not have, and closes a bag that says it is
    incomplete."""
    from std_msgs.msg import UInt8MultiArray

    from ev_common import messages
    from ev_common.cdr import encode_relay
    from ev_common.ros import PUBLISH_QOS
    from ev_common.topics import EXCHANGE_TOPIC, WHEELS_TOPIC
    from tests.ev_rig.graph_helpers import spinning_node

    wheels = messages.wheels_encoder().encode(0, (), [0.0] * 4, [0.0] * 4)
    bag = tmp_path / 'r.mcap'
    log = (tmp_path / 'recorder.log').open('w')
    rec = subprocess.Popen(['bash', str(NODES / 'recorder.sh'), '-p', f'bag:={bag}',
                            '-p', 'duration_s:=0.1'], stdout=log, stderr=subprocess.STDOUT,
                           start_new_session=True)
    try:
        with spinning_node('relay_test') as node:
            pub = node.create_publisher(UInt8MultiArray, EXCHANGE_TOPIC, PUBLISH_QOS)
            # transient local: the recorder gets it whenever its subscription matches
            pub.publish(encode_relay([(WHEELS_TOPIC, wheels), ('/plant/bogus', b'\x00' * 8)]))
            rec.wait(timeout=90)
    finally:
        if rec.poll() is None:
            os.killpg(rec.pid, signal.SIGKILL)
            rec.wait()
    text = (tmp_path / 'recorder.log').read_text()
    assert rec.returncode == 3, text
    assert f'{EXCHANGE_TOPIC} carries /plant/bogus, not one of the relayed topics' in text
    assert 'Traceback' not in text
    assert recording_problems(read_bag(bag).metadata)


def test_nan_in_a_command_stops_the_plant_before_integrating(tmp_path):
    """A controller that sends a NaN torque reference (here a stand-in for the left one, in
    this test process): the plant rejects the command with an error that names the inverter,
    the law and the parameter, and publishes no state after t_0 (nothing was integrated)."""
    import math

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from ev_common import messages
    from ev_common.ros import LOOP_QOS, PUBLISH_QOS, stamp_ns
    from ev_common.topics import CLOCK_TOPIC, WHEELS_TOPIC, command_topic
    from ev_controllers.inverter_controller import command_names, make_law
    from ev_controllers.params import load_inverter_controller_params

    params = make_law(load_inverter_controller_params(), 5e-5).params.tolist() + [0.0, 0.0]
    params[0] = math.nan
    enc = messages.command_encoder('dtc', command_names('dtc'))
    rclpy.init()
    node = rclpy.create_node('inverter_controller', namespace='left')
    pub = node.create_publisher(JointState, command_topic('left'), PUBLISH_QOS)
    clocks = []
    node.create_subscription(JointState, WHEELS_TOPIC,
                             lambda d: pub.publish(enc.encode(stamp_ns(d), params)), LOOP_QOS,
                             raw=True)
    node.create_subscription(JointTrajectory, '/differential/wheel_speed_reference',
                             lambda d: None, LOOP_QOS, raw=True)
    node.create_subscription(Clock, CLOCK_TOPIC, lambda d: clocks.append(stamp_ns(d)),
                             LOOP_QOS, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    procs = {}
    try:
        for name, args in (('driver', []), ('differential', []),
                           ('inverter_controller', ['right']),
                           ('plant', ['-p', 'expected_nodes:=[/driver, /differential, '
                                      '/left/inverter_controller, /right/inverter_controller]',
                                      '-p', 'duration_s:=1.0'])):
            log = (tmp_path / f'{name}.log').open('w')
            procs[name] = subprocess.Popen(['bash', str(NODES / f'{name}.sh'), *args],
                                           stdout=log, stderr=subprocess.STDOUT,
                                           start_new_session=True)
        deadline = time.monotonic() + 90
        while procs['plant'].poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        for p in procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
        node.destroy_node()
        rclpy.shutdown()
    log = (tmp_path / 'plant.log').read_text()
    assert procs['plant'].returncode == 3, log
    assert ("inverter left: command for law 'dtc' has non-finite parameters at [0]; "
            "not integrated") in log
    assert set(clocks) <= {0}


# --- the launcher dies or is signalled -------------------------------------------------------

def test_nodes_stop_when_the_launcher_is_killed(tmp_path):
    """kill -9 of the launcher mid-run (it cleans nothing up): every node it started gets
    SIGTERM from the kernel (PR_SET_PDEATHSIG) and exits, within 15 s (the recorder drains
    and closes its bag first, which it bounds to 5 s of quiet), and the nodes, exiting on
    that signal, remove their own shared-memory files: none of the run's is left. A Fast DDS
    file created during the run that no process uses (as a port file is that Fast DDS's own
    cleanup leaves when the nodes exit together) is removed by the last node out: a file the
    test plants stands for it."""
    with stepping_launcher(tmp_path, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL) as launcher:
        assert len(run_pids(launcher.pid)) >= 6
        files = launcher.run_files()
        assert files            # Fast DDS's shared-memory transport is in use
        planted = shm.SHM / f'fastrtps_port_left_by_test_{os.getpid()}'
        planted.write_bytes(b'')
        try:
            launcher.kill()
            launcher.wait()
            assert_nothing_of_the_run_is_left(launcher.pid, files, launcher.shm_before)
            assert not planted.exists()
        finally:
            planted.unlink(missing_ok=True)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signalled_launcher_cleans_up_and_says_what_is_left(tmp_path, sig):
    """SIGINT, SIGTERM or SIGHUP to the launcher mid-run: exit 130, no traceback, every node
    it started has stopped, and its summary says where the bag is and that the recording is
    incomplete (the bag's rig.recording says the same). The launcher stops the plant first: it
    stops stepping (exit 4, saying how far it got, not a fault), and the recorder, stopped
    after it, holds every tick the plant stepped (the bag ends where the plant's log says it
    stopped). (The wait is generous: the launcher gives each node 10 s to stop, and a loaded CI
    machine is slow.)"""
    import re
    bag = tmp_path / 'g.mcap'
    with stepping_launcher(tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True) as launcher:
        time.sleep(0.5)
        files = launcher.run_files()
        launcher.send_signal(sig)
        _out, err = launcher.communicate(timeout=120)
        assert launcher.returncode == 130, err
        assert 'Traceback' not in err and 'interrupted after' in err
        assert f'{bag}: the recording is incomplete' in err
        assert "'plant': 4" in err, err
        assert_nothing_of_the_run_is_left(launcher.pid, files, launcher.shm_before)
        problems = recording_problems(read_bag(bag).metadata)
        assert problems and problems[0] in err
        stopped = re.search(r'stopped before the run\'s end: (\d+) of \d+ ticks done',
                            (tmp_path / 'g.logs' / 'plant.log').read_text())
        assert stopped, 'the plant was not stopped by the signal'
        ticks = int(stopped.group(1))
        assert f'the recording ends at t = {ticks * 1e-3:.6f} s' in problems[0], problems


# --- two runs at once ------------------------------------------------------------------------

def test_two_graphs_started_together_do_not_mix(tmp_path):
    """Two graphs of different scenarios (motor-only and vehicle mechanics, whose commands
    differ from the first vehicle period) started at the same moment from the same
    environment (same ROS_DOMAIN_ID): the second finds the domain held and takes another
    (ev_common.domain), so both runs complete and each bag is its own scenario's, byte for
    byte the composed runner's (one message of the other run would break that)."""
    duration = 0.1
    codes = {}

    def one(mechanics):
        codes[mechanics] = run_graph('paper_route', mechanics, duration,
                                     tmp_path / f'{mechanics}.mcap', tmp_path / mechanics)
    threads = [threading.Thread(target=one, args=(m,)) for m in ('motor_only', 'vehicle')]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    domains = {(tmp_path / m / 'domain').read_text() for m in ('motor_only', 'vehicle')}
    assert len(domains) == 2, domains
    composed = {}
    for mechanics in ('motor_only', 'vehicle'):
        assert codes[mechanics]['plant'] == 0 and codes[mechanics]['recorder'] == 0, codes
        composed[mechanics] = run(resolve(Scenario(mechanics=mechanics, duration_s=duration)),
                                  tmp_path / f'c_{mechanics}.mcap', progress=False).bag_path
        assert_same_run(tmp_path / f'{mechanics}.mcap', composed[mechanics])
    # the two scenarios' data differ, so a mixed bag could not pass for either
    a, b = (read_bag(composed[m]).topic('/plant/wheels') for m in ('motor_only', 'vehicle'))
    assert a != b


# --- replay ----------------------------------------------------------------------------------

@pytest.mark.parametrize('marked_incomplete', [False, True])
def test_replay_of_a_rig_bag_runs_to_its_end(tmp_path, marked_incomplete):
    """Every topic of a composed runner's bag (the graph's bags are its bytes, test_graph.py)
    replayed as fast as it goes into a subscriber of every topic: the replay exits 0, says it
    replayed every message of the bag, and each one arrives with its recorded bytes. A bag
    marked incomplete is refused by name unless the replay is asked to take it; then it runs to
    the end of what is there."""
    from ev_common.bag import BagWriter, mark_recording
    from ev_common.ros import RECORD_QOS
    from ev_common.topics import TOPICS

    bag = run(resolve(Scenario(duration_s=0.05)), tmp_path / 'c.mcap', progress=False).bag_path
    recorded = read_bag(bag)
    if marked_incomplete:
        cut = tmp_path / 'cut.mcap'
        meta = {k: v for k, v in recorded.metadata.items() if k != 'rig.recording'}
        with BagWriter(cut, TOPICS, meta) as w:
            for topic, msgs in recorded.messages.items():
                for t, data in msgs:
                    w.write(topic, t, data)
            mark_recording(w, ['the recording ends at t = 0.050000 s of 1.000000 s (test)'])
        bag, recorded = cut, read_bag(cut)
        refused = subprocess.run(['bash', str(NODES / 'replay.sh'), '-p', f'bag:={bag}'],
                                 capture_output=True, text=True, timeout=120)
        assert refused.returncode == 3 and 'the recording is incomplete' in refused.stderr
        assert 'accept_incomplete' in refused.stderr and 'Traceback' not in refused.stderr
    from ev_common.ros import message_class
    got: dict[str, list[bytes]] = {t: [] for t in recorded.messages}
    with spinning_node('replay_capture') as node:
        for topic in recorded.messages:
            node.create_subscription(message_class(recorded.types[topic]), topic,
                                     lambda d, topic=topic: got[topic].append(d), RECORD_QOS,
                                     raw=True)
        args = ['-p', 'accept_incomplete:=true'] if marked_incomplete else []
        replay = subprocess.run(['bash', str(NODES / 'replay.sh'), '-p', f'bag:={bag}', *args],
                                capture_output=True, text=True, timeout=120)
        total = sum(len(m) for m in recorded.messages.values())
        deadline = time.monotonic() + 10
        while sum(map(len, got.values())) < total and time.monotonic() < deadline:
            time.sleep(0.1)
    assert replay.returncode == 0, replay.stderr
    assert f'replayed {total} messages' in replay.stderr
    assert {t: sorted(m) for t, m in got.items()} == \
        {t: sorted(d for _t, d in m) for t, m in recorded.messages.items()}


def test_a_node_that_crashes_in_its_ros_teardown_keeps_the_status_it_gave(tmp_path, capsys):
    """A node logs its exit status before it tears ROS down (ev_common.ros); if the teardown
    then crashes (SIGSEGV: seen once after a peer was SIGKILLed), the launcher reports the
    status the node gave and says what happened. A node killed before it gave one (no such
    line) keeps its signal."""
    from ev_common.node_process import EXIT_STATUS_MARK
    from ev_rig.graph.launcher import _status
    (tmp_path / 'recorder.log').write_text(f'fault: recorder: incomplete\nstats: cpu_s=1.0\n'
                                           f'{EXIT_STATUS_MARK}3\n')
    (tmp_path / 'plant.log').write_text('[INFO] [plant]: starting: 100 ticks of 1 ms\n')
    assert _status('recorder', -signal.SIGSEGV, tmp_path) == 3
    assert 'recorder exited 3 and then died of -11 (SIGSEGV)' in capsys.readouterr().err
    assert _status('plant', -signal.SIGKILL, tmp_path) == -signal.SIGKILL
    assert _status('recorder', 0, tmp_path) == 0

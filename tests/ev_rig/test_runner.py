"""The composed runner's command line: named errors for bad input, a readable bag after
Ctrl-C, bit-identical bags run after run, bags every ROS bag reader decodes, and a trip that
stops a run."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ev_common.bag import read_bag, read_metadata, recording_problems
from ev_common.topics import CONTRACT_VERSION, SWITCHING_MODE_TOPICS, TOPICS
from ev_driver.profiles import DATA_DIR
from ev_plant.host import PlantHost
from ev_plant.plant import PlantError
from ev_rig.analysis.metrics import analyze
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'
#: The topics of a tick-mode run (the per-period ones exist only in switching mode).
TICK_TOPICS = [t for t in TOPICS if t.name not in SWITCHING_MODE_TOPICS]


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'ev_rig.run', '--quiet', *args],
                          capture_output=True, text=True, timeout=timeout)


def test_unknown_route_is_named():
    r = cli('--route', 'paper_rout')
    assert r.returncode == 2 and "unknown route or cycle 'paper_rout'" in r.stderr


def test_route_with_time_going_backwards_is_named(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text((DATA_DIR / 'paper_route.yaml').read_text().replace('t_end_s: 12.0',
                                                                        't_end_s: 9.0'))
    r = cli('--route', str(bad))
    assert r.returncode == 2 and 'phases[3].t_end_s: time must increase' in r.stderr


def test_unknown_controller_is_named():
    r = cli('--torque-controller', 'dtx')
    assert r.returncode == 2 and "unknown torque controller 'dtx'" in r.stderr


def test_parameter_file_with_a_wrong_key_is_named(tmp_path):
    doc = yaml.safe_load((CONFIG / 'controllers.yaml').read_text())
    doc['/**/inverter_controller']['ros__parameters']['speed_pi']['kp_nm'] = 1.0
    bad = tmp_path / 'controllers.yaml'
    bad.write_text(yaml.safe_dump(doc))
    r = cli('--controller-params', str(bad))
    assert r.returncode == 2 and 'unknown parameter speed_pi.kp_nm' in r.stderr
    doc = yaml.safe_load((CONFIG / 'plant.yaml').read_text())
    doc['plant']['ros__parameters']['motor']['r_s'] = 0.2
    bad = tmp_path / 'plant.yaml'
    bad.write_text(yaml.safe_dump(doc))
    r = cli('--plant-params', str(bad))
    assert r.returncode == 2 and 'unknown parameter motor.r_s' in r.stderr


MS = 1_000_000


def _check_complete(path: Path) -> int:
    """Every topic's messages are there on its schedule (ev_common.topics.SCHEDULES: per tick
    of 1 ms or per vehicle period of 10 ms), consecutive, with no gaps, up to the ticks the
    plant advanced: returns that tick count."""
    bag = read_bag(path)
    n = len(bag.topic('/plant/wheels')) - 1
    for topic in TICK_TOPICS:
        t = np.array([m[0] for m in bag.topic(topic.name)])
        step = 10 * MS if topic.schedule.startswith('vehicle') else MS
        first = step if topic.schedule.endswith('_output') else 0
        assert t[0] == first and np.all(np.diff(t) == step), topic.name
        # the last: the plant's outputs up to the last whole step; inputs up to the last step
        # begun (an interrupted vehicle period has its driver command, not yet its state)
        if topic.schedule.endswith('_input'):
            assert t[-1] == (n * MS - 1) // step * step, topic.name
        else:
            assert t[-1] == n * MS // step * step, topic.name
    return n


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_leaves_a_readable_bag(tmp_path, signum):
    """SIGINT (Ctrl-C) or SIGTERM while running: exit code 130, a complete bag of everything up
    to then."""
    bag = tmp_path / 'run.mcap'
    # a 1800 s cycle: it cannot end on its own before the signal (the 20 s route at ~11x real
    # time could, on a fast moment, between the progress line and the signal)
    proc = subprocess.Popen([sys.executable, '-m', 'ev_rig.run', '--route', 'wltc_class3b',
                             '--record', 'full', '--out', str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # progress lines (not a terminal: one per 10 %) prove the loop is running
        deadline = time.monotonic() + 90
        line = ''
        while 'sim' not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()
        assert 'sim' in line, 'the run did not start'
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=120)      # a hang guard, generous for a loaded CI
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert 'interrupted' in out
    assert not (tmp_path / 'run.mcap.partial').exists()
    n = _check_complete(bag)
    assert 0 < n < 1_800_000
    # whole up to the interruption, but not the run asked for: the bag says so
    from ev_common.bag import recording_problems
    problems = recording_problems(read_bag(bag).metadata)
    assert len(problems) == 1 and 'interrupted' in problems[0]


# the 11th /plant/wheels: the initial one and ticks 0..9, the first vehicle period's last
# tick; the 2nd /driver/command: the second vehicle period's first message
@pytest.mark.parametrize('topic,count', [('/plant/wheels', 11), ('/driver/command', 2)])
def test_a_signal_mid_tick_stops_the_run_after_that_tick(tmp_path, topic, count):
    """SIGINT delivered in the middle of a tick (right after its /plant/wheels of a vehicle
    period's last tick, before that period's /plant/state; or right after a period's first
    message) stops the run only once the tick is whole: the bag is complete up to its last
    tick, and says it was interrupted. (The signal is sent from the bag's tap, so it lands at
    that exact point every time; the subprocess test above cannot aim.)"""
    bag = tmp_path / 'run.mcap'

    class SignalOnce:
        count = 0

        def message(self, name, _t_ns, _data):
            if name == topic:
                self.count += 1
                if self.count == count:
                    signal.raise_signal(signal.SIGINT)

        def frame(self, _data, entries, topics_by_channel):
            for cid, _slot, _rel in entries:
                self.message(topics_by_channel[cid], None, None)

    result = run(resolve(Scenario(duration_s=0.1, recording='full')), bag, progress=False,
                 live=SignalOnce())
    assert result.interrupted and result.ticks == (10 if topic == '/plant/wheels' else 11)
    assert _check_complete(bag) == result.ticks
    from ev_common.bag import recording_problems
    assert 'interrupted' in recording_problems(read_bag(bag).metadata)[0]


def test_a_signal_during_a_compiled_period_stops_the_run_at_its_end(tmp_path, monkeypatch):
    """Without a live view the compiled tick writes a vehicle period's ticks as one block, so
    a stop asked while a period runs (here: SIGINT from the driver's command of the second
    period, at 10 ms) takes effect at that period's end: 20 whole ticks, each period with its
    state, and the bag says it was interrupted."""
    from ev_driver.driver import Driver
    command = Driver.command

    def command_then_signal(self, t_s):
        if t_s == 0.01:
            signal.raise_signal(signal.SIGINT)
        return command(self, t_s)
    monkeypatch.setattr(Driver, 'command', command_then_signal)
    bag = tmp_path / 'run.mcap'
    result = run(resolve(Scenario(duration_s=0.1, recording='full')), bag, progress=False)
    assert result.interrupted and result.ticks == 20
    assert _check_complete(bag) == 20
    assert len(read_bag(bag).topic('/plant/state')) == 3     # t_0, and both periods' ends


def test_same_configuration_gives_bit_identical_bags(tmp_path):
    """The same scenario to the same file name (a bag names its own file in its rosbag2
    record) in two folders: the same bytes."""
    r = resolve(Scenario(duration_s=0.2))
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    a = run(r, tmp_path / 'a' / 'run.mcap', progress=False).bag_path.read_bytes()
    b = run(r, tmp_path / 'b' / 'run.mcap', progress=False).bag_path.read_bytes()
    assert a == b


def test_bag_decodes_with_mcap_ros2_and_rosbags(tmp_path):
    path = run(resolve(Scenario(duration_s=0.05)), tmp_path / 'c.mcap', progress=False).bag_path
    assert _check_complete(path) == 50
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts = {}
    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/plant/samples':     # 10 ticks of 20 periods, 36 fields
                assert len(msg.data) == 200 * 36
    # per tick: 50 and the initial state; per vehicle period: 5 and the initial clock / state
    assert counts == {'/clock': 6, '/driver/command': 5, '/differential/wheel_speed_reference': 5,
                      '/inverter/left/command': 50, '/inverter/right/command': 50,
                      '/plant/wheels': 51, '/plant/state': 6, '/plant/samples': 5}
    from rosbags.highlevel import AnyReader
    n = 0
    with AnyReader([path]) as reader:
        for connection, _t, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == '/plant/wheels':
                assert msg.name == ['fl', 'fr', 'rl', 'rr']
            n += 1
    assert n == sum(counts.values())


def test_nan_in_a_command_is_rejected_not_integrated():
    r = resolve(Scenario(duration_s=0.01))
    from ev_controllers.inverter_controller import make_law_by_name
    host = PlantHost(r.plant, lambda n: make_law_by_name(n, r.controller, r.plant.sim.ts_s))
    params = np.append(make_law_by_name('dtc', r.controller, r.plant.sim.ts_s).params, [0, 0])
    params[0] = np.nan
    with pytest.raises(PlantError, match=r"inverter left: command for law 'dtc' has non-finite "
                                         r"parameters at \[0\]; not integrated"):
        host.set_law_command('left', 'dtc', params)
    with pytest.raises(PlantError, match='no law command'):
        host.step([0.0, 0.0, 0.0, 0.0])
    assert host.plant.period_index == 0
    # the brake torques at the command's end: NaN or negative is named, beyond the plant's
    # brake_torque_max_n_m saturates there
    good = np.append(make_law_by_name('dtc', r.controller, r.plant.sim.ts_s).params, [0, 0])
    for bad in (np.nan, -1.0):
        cmd = good.copy()
        cmd[-1] = bad
        with pytest.raises(PlantError, match=r'inverter right \(brake_torque_n_m_front, '
                                             r'brake_torque_n_m_rear\): brake torque of wheel 3'):
            host.set_law_command('right', 'dtc', cmd)
    cmd = good.copy()
    cmd[-2] = 1e9
    host.set_law_command('right', 'dtc', cmd)
    assert host.plant.brake_torque_n_m[1] == r.plant.vehicle.brake_torque_max_n_m


def test_recording_profiles_keep_samples_only_where_asked(tmp_path):
    """windows: /plant/samples exactly of the vehicle periods with a tick that starts inside a
    window, every other topic on its schedule; ticks: no samples; full: every period. The other
    topics of all three bags are the same bytes (the profile changes what is kept, not the
    run)."""
    base = dict(route='wltc_class3b', mechanics='motor_only', duration_s=0.3)
    paths = {}
    for rec, windows in (('full', ()), ('windows', ((0.05, 0.1), (0.2, 0.2505))),
                         ('ticks', ())):
        r = resolve(Scenario(**base, recording=rec, sample_windows_s=windows))
        paths[rec] = run(r, tmp_path / f'{rec}.mcap', progress=False).bag_path
    bags = {k: read_bag(p) for k, p in paths.items()}
    t_ms = [t // 1_000_000 for t, _d in bags['windows'].topic('/plant/samples')]
    # samples are stamped at the vehicle period's end: ticks 50..99 are the periods 5..9 and
    # ticks 200..250 (t_a = 250.0 ms is inside [0.2, 0.2505)) the periods 20..25
    assert t_ms == list(range(60, 101, 10)) + list(range(210, 261, 10))
    assert len(bags['full'].topic('/plant/samples')) == 30
    assert '/plant/samples' not in bags['ticks'].messages
    full = dict(bags['full'].topic('/plant/samples'))
    assert all(full[t] == d for t, d in bags['windows'].topic('/plant/samples'))
    for topic in TICK_TOPICS:
        if topic.name != '/plant/samples':
            for k in ('windows', 'ticks'):
                assert bags[k].topic(topic.name) == bags['full'].topic(topic.name), topic.name
    with pytest.raises(ValueError, match='recording must be one of'):
        resolve(Scenario(**base, recording='some'))
    with pytest.raises(ValueError, match='sample window'):
        resolve(Scenario(**base, recording='windows', sample_windows_s=((2.0, 1.0),)))


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_chunked_reader_equals_the_mcap_reader(tmp_path, compression):
    """ev_common.bag.iter_topic_blocks (compiled chunk scan, fixed-layout blocks) against the
    mcap package's reader: the same messages, bytes and log times, topic by topic, in order;
    chunk size small so that messages span many chunks."""
    from ev_common.bag import BagWriter, iter_topic_blocks
    r = resolve(Scenario(duration_s=0.05))
    path = run(r, tmp_path / 'a.mcap', progress=False, compression=compression).bag_path
    ref = read_bag(path)
    got: dict = {}
    for topic, times, block in iter_topic_blocks(path, ref.messages):
        rows = block if isinstance(block, list) else [b.tobytes() for b in block]
        got.setdefault(topic, []).extend(zip(times.tolist(), rows))
    assert got == ref.messages
    # messages of varying length come back as a list of bytes
    other = tmp_path / 'b.mcap'
    with BagWriter(other, TICK_TOPICS, chunk_size=64) as bag:
        for k, data in enumerate((b'\x00\x01\x00\x00abc', b'\x00\x01\x00\x00abcdef')):
            bag.write('/clock', k, data)
    (topic, times, block), = iter_topic_blocks(other, ['/clock'])
    assert block == [b'\x00\x01\x00\x00abc', b'\x00\x01\x00\x00abcdef']


@pytest.mark.parametrize('field,files,named', [
    ('plant_params_file', ('plant.yaml', 'controllers_loss_min_flux.yaml'),
     'given as plant parameters, but it configures none of plant'),
    ('controllers_file', ('controllers.yaml', 'iron_loss.plant.yaml'),
     'given as controller parameters, but it configures none of differential'),
])
def test_a_file_for_another_node_is_not_silently_ignored(field, files, named):
    """A layered file that configures none of the nodes that read the set (a controllers
    overlay given as the plant's, or the reverse) is an error naming the file, its sections
    and that it would not be applied: ROS 2 would ignore it without a word."""
    import os

    from ev_common.config import ConfigError, config_dir
    path = os.pathsep.join(str(config_dir() / f) for f in files)
    with pytest.raises(ConfigError, match=named) as err:
        resolve(Scenario(duration_s=0.01, **{field: path}))
    assert files[1] in str(err.value) and 'would not be applied' in str(err.value)


def test_a_bag_of_another_contract_is_named(tmp_path):
    """A bag whose rig.contract is not this rig's (or missing: contract v1 wrote none) is
    refused by the analysis with the version named, not misread."""
    from ev_common.bag import BagError, BagWriter, read_metadata
    from ev_rig.analysis.metrics import load_run
    good = run(resolve(Scenario(duration_s=0.02)), tmp_path / 'v2.mcap',
               progress=False).bag_path
    assert load_run(good).t_cmd.size == 20
    meta = {k: v for k, v in read_metadata(good).items() if k != 'rig.contract'}
    old = tmp_path / 'v1.mcap'
    with BagWriter(old, TOPICS, meta) as bag:
        for topic, msgs in read_bag(good).messages.items():
            for t, data in msgs:
                bag.write(topic, t, data)
    with pytest.raises(BagError, match=f'written with topic contract v1; this rig reads '
                                       f'v{CONTRACT_VERSION}'):
        load_run(old)


def test_a_run_of_part_of_a_vehicle_period_is_named():
    """The vehicle-rate topics come once per 10 ms period: a run must be a whole number of
    them (named, with the fix), not silently cut or padded."""
    with pytest.raises(ValueError, match=r'duration_s 0.005 s is not a whole number of vehicle '
                                         r'periods \(sim.tv_s = 0.01 s\)'):
        resolve(Scenario(duration_s=0.005))
    assert resolve(Scenario(duration_s=0.03)).n_vehicle_periods == 3


def test_a_cycles_ramp_gives_the_loops_its_per_tick_references(tmp_path):
    """WLTC class 3b's first 30 s (standstill, then its first acceleration and braking): with
    the references every 10 ms and their rate, the reference each tick's speed loops follow is
    the one the driver gives every tick (overlay reference_per_tick.plant.yaml), to rounding
    (1e-9 rad/s: the ramp and the trace's interpolation round differently), and the trace's
    own value at the tick (a second method: the profile's interpolation)."""
    import os

    from ev_driver.profiles import load_profile
    from ev_plant.params import default_plant_params_file
    from ev_rig.analysis.metrics import load_run
    per_tick = os.pathsep.join([str(default_plant_params_file()), str(
        default_plant_params_file().with_name('reference_per_tick.plant.yaml'))])
    refs = {}
    for name, plant in (('ramp', None), ('per_tick', per_tick)):
        r = resolve(Scenario(route='wltc_class3b', duration_s=30.0, plant_params_file=plant,
                             recording='ticks'))
        d = load_run(run(r, tmp_path / f'{name}.mcap', progress=False).bag_path)
        refs[name] = (d.t_cmd, d.wheel_ref, d.driver['speed_reference_m_per_s'])
    t, ramp, v_ramp = refs['ramp']
    np.testing.assert_array_equal(t, refs['per_tick'][0])
    np.testing.assert_allclose(ramp, refs['per_tick'][1], atol=1e-9, rtol=0)
    trace = load_profile('wltc_class3b')
    v = np.array([trace.setpoint(x).speed_m_per_s for x in t])
    np.testing.assert_allclose(v_ramp, v, atol=1e-12, rtol=0)
    assert np.ptp(v) > 5.0           # the slice accelerates: a staircase would be off by ~0.01


def test_a_trip_that_stops_the_run_is_a_result(tmp_path):
    """The paper's controllers without a current limit magnetise both motors of a side from
    zero flux at ~320 A each: with the protection's 400 A per leg both inverters trip within
    the first vehicle period. With on_trip: stop the run ends at that period's end (10 ms), not
    as an interruption: the recording is complete and holds its 10 ticks, the analysis names
    the trips the plant latched (from /plant/state), and the same run with on_trip: continue
    goes on to its end."""
    stop = tmp_path / 'stop.plant.yaml'
    stop.write_text('plant:\n  ros__parameters:\n    protection:\n      on_trip: stop\n')
    s = Scenario(duration_s=0.05).with_plant_overlay(
        os.pathsep.join([str(CONFIG / 'protection.plant.yaml'), str(stop)]))
    result = run(resolve(s), tmp_path / 'stop.mcap', progress=False)
    assert result.stopped_by_trip and not result.interrupted
    assert result.ticks == 10
    assert [(e.inverter, e.protection) for e in result.trips] == [
        ('left', 'overcurrent'), ('right', 'overcurrent')]
    assert all(0.0 < e.time_s < 0.01 and e.value > 400.0 for e in result.trips)
    meta = read_metadata(result.bag_path)
    assert recording_problems(meta) == []
    assert yaml.safe_load(meta['rig.pacing']['yaml'])['ticks'] == 10
    m, _d = analyze(result.bag_path)
    assert m.trips == result.trips
    on = run(resolve(Scenario(duration_s=0.05).with_plant_overlay(
        str(CONFIG / 'protection.plant.yaml'))), tmp_path / 'on.mcap', progress=False)
    assert on.ticks == 50 and not on.stopped_by_trip and on.trips == result.trips


def test_the_graph_refuses_a_trip_that_stops_the_run(tmp_path, capsys):
    """on_trip: stop is the composed runner's; the graph names it before any node starts."""
    from ev_rig.graph.launcher import main as graph_main
    stop = tmp_path / 'stop.plant.yaml'
    stop.write_text('plant:\n  ros__parameters:\n    protection:\n      on_trip: stop\n')
    assert graph_main(['--duration', '0.01', '--plant-overlay', str(stop),
                       '--out', str(tmp_path / 'g.mcap')]) == 2
    assert 'protection.on_trip: stop ends a run on the composed runner' in capsys.readouterr().err


def test_a_full_disk_is_named_and_what_was_written_is_kept(tmp_path):
    """A run whose bag does not fit its disk (a 2 MB tmpfs, ~9 MB of bag): one error line that
    names the bag, the system's reason and the partial recording with the command that
    recovers it, exit 3, no traceback; the partial file holds complete records of the run's
    start, which the salvage recovers. Needs a tmpfs mount (root in the rig's container)."""
    import shutil

    from ev_common.salvage import salvage
    disk = tmp_path / 'disk'
    disk.mkdir()
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=2m', 'tmpfs', str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip('cannot mount a tmpfs here (needs root)')
    try:
        bag = disk / 'r.mcap'
        p = cli('--duration', '1', '--out', str(bag), timeout=300)
        assert p.returncode == 3, p.stderr[-2000:]
        assert 'Traceback' not in p.stderr
        (line,) = [ln for ln in p.stderr.splitlines() if ln.startswith('error: ')]
        assert f'cannot write the bag {bag}: No space left on device' in line
        assert f'{bag}.partial (python -m ev_rig.analyze {bag}.partial --salvage' in line
        kept = tmp_path / 'kept.mcap.partial'
        shutil.copy(f'{bag}.partial', kept)
    finally:
        subprocess.run(['umount', str(disk)], check=True)
    report = salvage(kept, tmp_path / 'kept.salvaged.mcap')
    assert report.messages > 100

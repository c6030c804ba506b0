"""The live view: a WebSocket client (as Foxglove is one) connects to the rig's Foxglove server
while a run goes, reads the advertised channels (the rig's topics, CDR with their ros2msg
schemas) and receives messages it decodes as the bag's own. Protocol: foxglove.sdk.v1, the
subprotocol foxglove-sdk 0.30 speaks (foxglove.websocket.v1's ops: advertise as JSON,
messageData as binary opcode 1, u32 subscription, u64 log time, payload).
"""
import json
import socket
import struct
import subprocess
import sys
import time

import pytest

from ev_common.bag import message_definition
from ev_common.cdr import decode_joint_state
from ev_common.topics import TOPICS, WHEEL_NAMES, WHEELS_TOPIC


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _listen(port: int, want: tuple[str, ...], n: int, timeout_s: float = 120.0):
    """Connect (retrying while the run starts), subscribe to ``want``; return the advertised
    channels, up to ``n`` messages per wanted topic as (log time, payload), and the server's
    capabilities (its serverInfo) with the times it broadcast (binary opcode 2, u64 ns)."""
    from websockets.sync.client import connect
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            ws = connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                         open_timeout=2)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    channels, got = {}, {t: [] for t in want}
    server = {'capabilities': [], 'times': []}
    with ws:
        while time.monotonic() < deadline and any(len(v) < n for v in got.values()):
            try:
                frame = ws.recv(timeout=5)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get('op') == 'serverInfo':
                    server['capabilities'] = msg.get('capabilities', [])
                if msg.get('op') == 'advertise':
                    new = {c['topic']: c for c in msg['channels']}
                    channels.update(new)
                    subs = [{'id': c['id'], 'channelId': c['id']} for t, c in new.items()
                            if t in want]
                    if subs:
                        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
            elif frame[0] == 2:
                server['times'].append(struct.unpack_from('<Q', frame, 1)[0])
            elif frame[0] == 1:
                sub, t_ns = struct.unpack_from('<IQ', frame, 1)
                topic = next(t for t, c in channels.items() if c['id'] == sub)
                if len(got[topic]) < n:
                    got[topic].append((t_ns, bytes(frame[13:])))
    return channels, got, server


def _check(channels, got):
    assert {t.name for t in TOPICS} <= set(channels)
    for t in TOPICS:
        c = channels[t.name]
        assert c['encoding'] == 'cdr' and c['schemaEncoding'] == 'ros2msg'
        assert c['schemaName'] == t.type and c['schema'] == message_definition(t.type)
    wheels = got[WHEELS_TOPIC]
    assert len(wheels) >= 3
    for t_ns, data in wheels:
        stamp, _frame, names, _p, vel, _e = decode_joint_state(data)
        assert stamp == t_ns and tuple(names) == WHEEL_NAMES and len(vel) == 4
    stamps = [t for t, _d in wheels]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)


@pytest.mark.parametrize('entry', ['ev_rig.run', 'ev_rig.graph'])
def test_a_client_sees_the_rigs_topics_live(tmp_path, entry):
    """The composed runner (``--live``) and the graph launcher (``--live``: its recorder
    streams), paced at real time so the run lasts while the client listens. The server
    declares the Time capability and broadcasts the simulated time, which only moves forward
    and stays within the run, and the terminal stays free of the SDK's refusals."""
    port = _free_port()
    extra = ['--quiet'] if entry == 'ev_rig.run' else ['--no-analyze']
    run = subprocess.Popen([sys.executable, '-m', entry, '--duration', '3', '--real-time',
                            '--live', f'127.0.0.1:{port}', '--out', str(tmp_path / 'l.mcap'),
                            *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        channels, got, server = _listen(port, (WHEELS_TOPIC,), 5)
        out, err = run.communicate(timeout=180)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err[-2000:]
    assert f'ws://127.0.0.1:{port}' in err
    _check(channels, got)
    assert 'time' in server['capabilities']
    times = server['times']
    assert times and times == sorted(times) and times[-1] <= 3_000_000_000
    assert 'does not support time' not in out + err
    # what was streamed is what was recorded
    from ev_common.bag import read_bag
    recorded = dict(read_bag(tmp_path / 'l.mcap').topic(WHEELS_TOPIC))
    assert all(recorded[t] == d for t, d in got[WHEELS_TOPIC])


def test_the_server_stays_on_loopback_and_a_busy_port_is_named(tmp_path):
    from ev_rig.graph.live import LiveView
    view = LiveView(TOPICS, port=0)
    try:
        assert view.host == '127.0.0.1'
        p = subprocess.run([sys.executable, '-m', 'ev_rig.run', '--duration', '0.01', '--live',
                            f'127.0.0.1:{view.port}', '--out', str(tmp_path / 'x.mcap'),
                            '--quiet'], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and f'cannot listen on 127.0.0.1:{view.port}' in p.stderr
        assert 'Traceback' not in p.stderr
    finally:
        view.close()


def test_the_shipped_layout_is_current_and_names_real_fields():
    """docs/foxglove/ev_rig.json is what ``python -m ev_rig.graph.live`` writes now, and every
    message path in it is a field of a topic of the contract, its index inside the array that
    topic carries (a stale index after a contract change would plot the wrong signal)."""
    import re
    from pathlib import Path

    from ev_common.messages import plant_state_names
    from ev_common.topics import DRIVER_CHANNELS, PLANT_STATE_TOPIC
    from ev_controllers.dtc import PARAM_NAMES, STATE_NAMES
    from ev_controllers.inverter_controller import command_names
    from ev_rig.graph.live import layout
    shipped = json.loads((Path(__file__).resolve().parents[2] / 'docs' / 'foxglove'
                          / 'ev_rig.json').read_text())
    assert shipped == json.loads(json.dumps(layout(STATE_NAMES)))
    sizes = {PLANT_STATE_TOPIC: {'data': len(plant_state_names(STATE_NAMES, STATE_NAMES))},
             WHEELS_TOPIC: {'velocity': 4, 'effort': 4},
             '/differential/wheel_speed_reference': {'points[0].velocities': 4},
             '/inverter/left/command': {'position': len(command_names('dtc'))},
             '/driver/command': {'position': len(DRIVER_CHANNELS)}}
    assert command_names('dtc')[4] == PARAM_NAMES[4] == 'torque_band_n_m'
    paths = re.findall(r'"value": "([^"]+)"', json.dumps(shipped))
    assert len(paths) > 15
    for p in paths:
        topic, field, index = re.fullmatch(r'(/[\w/]+)\.([\w.\[\]]+)\[(\d+)\]', p).groups()
        assert topic in {t.name for t in TOPICS}, p
        assert int(index) < sizes[topic][field], p

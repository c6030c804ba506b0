"""The rig's Fast DDS profiles (ros2_ws/config/dds, the graph launcher's --dds-profile) applied
to every node: read from each node's own sockets while it runs (/proc), shared memory only
leaves no node a UDP socket, UDPv4 on the loopback binds every one to 127.0.0.1; and the bag is
the composed runner's, message for message. Without a profile each node gets rmw_fastrtps's
localhost transports (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, scripts/env.sh). Bad input is
named before any node starts."""
import os
from pathlib import Path

import pytest

from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve
from ev_rig.graph.launcher import dds_profile_env, main, run_graph
from ev_rig.testing import assert_same_run

DDS = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config' / 'dds'
WINDOW_S = 0.1


def _udp_sockets() -> dict[str, str]:
    """inode -> local address (hex ip:port as /proc/net/udp gives it) of this machine's UDPv4
    and UDPv6 sockets."""
    out = {}
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                out[cols[9]] = cols[1]
        # a socket's columns: sl, local, remote, st, queues, tr, retrnsmt, uid, timeout, inode
    return out


def _node_udp_addresses(procs) -> dict[str, list[str]]:
    """Per node process: the local addresses of the UDP sockets it holds open."""
    udp = _udp_sockets()
    out = {}
    for name, proc in procs.items():
        inodes = []
        fd_dir = Path(f'/proc/{proc.pid}/fd')
        for fd in fd_dir.iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith('socket:['):
                inodes.append(target[8:-1])
        out[name] = [udp[i] for i in inodes if i in udp]
    return out


def _run(tmp_path, profile):
    seen = {}

    def look(procs):
        seen.update(_node_udp_addresses(procs))
    codes = run_graph('paper_route', None, WINDOW_S, tmp_path / 'g.mcap', tmp_path / 'logs',
                      step_timeout_s=10.0, on_running=look, dds_profile=profile)
    assert all(c == 0 for c in codes.values()), codes
    return tmp_path / 'g.mcap', seen


@pytest.fixture(scope='module')
def composed(tmp_path_factory):
    path = tmp_path_factory.mktemp('dds') / 'c.mcap'
    return run(resolve(Scenario(duration_s=WINDOW_S)), path, progress=False).bag_path


def test_shared_memory_only_leaves_no_node_a_udp_socket(tmp_path, composed):
    bag, seen = _run(tmp_path, DDS / 'shm_only.xml')
    assert set(seen) >= {'plant', 'recorder', 'inverter_controller_left'}
    assert all(not addresses for addresses in seen.values()), seen
    assert_same_run(bag, composed)


def test_udp_on_the_loopback_binds_every_socket_to_127_0_0_1(tmp_path, composed):
    bag, seen = _run(tmp_path, DDS / 'udp_loopback.xml')
    assert all(addresses for addresses in seen.values()), seen      # UDP is the transport
    # 127.0.0.1 as /proc/net/udp writes it: little-endian hex, then the port
    assert all(a.split(':')[0] == '0100007F' for addresses in seen.values()
               for a in addresses), seen
    assert_same_run(bag, composed)


def test_a_bad_profile_is_named_before_any_node_starts(tmp_path, capsys):
    with pytest.raises(ValueError, match='DDS profile not found'):
        dds_profile_env(tmp_path / 'missing.xml')
    (tmp_path / 'not.xml').write_text('<CycloneDDS/>')
    with pytest.raises(ValueError, match='not a Fast DDS XML profiles file'):
        dds_profile_env(tmp_path / 'not.xml')
    assert main(['--duration', '0.1', '--out', str(tmp_path / 'g.mcap'), '--dds-profile',
                 str(tmp_path / 'missing.xml')]) == 2
    assert 'DDS profile not found' in capsys.readouterr().err
    assert not (tmp_path / 'g.logs' / 'plant.log').exists()

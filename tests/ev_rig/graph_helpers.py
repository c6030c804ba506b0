"""What the graph tests share: comparing a graph's bag with the composed runner's, and finding
the processes of one launched run (by the RIG_LAUNCHER_PID the launcher gives its nodes), so a
test signals and checks only what it started."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from ev_common import rosbag2
from ev_common.bag import read_bag

#: The module each node process runs (its command line), by the launcher's name for it.
NODE_MODULES = {'plant': 'ev_plant.plant_node', 'recorder': 'ev_rig.graph.recorder_node',
                'driver': 'ev_driver.driver_node',
                'differential': 'ev_controllers.differential_node',
                'inverter_controller_left': 'ev_controllers.inverter_controller_node',
                'inverter_controller_right': 'ev_controllers.inverter_controller_node'}


def per_topic(path: Path) -> tuple[dict[str, list[tuple[int, bytes]]], dict]:
    """A bag's messages per topic, in stamp order, and its metadata of the run (without the
    rosbag2 record, which names the bag's own file and counts its messages)."""
    bag = read_bag(path)
    meta = {k: v for k, v in bag.metadata.items() if k != rosbag2.RECORD_NAME}
    return {t: sorted(m) for t, m in bag.messages.items()}, meta


def channel_metadata(path: Path) -> dict[str, dict[str, str]]:
    """Per topic the metadata of its channel (offered QoS, type hash)."""
    from mcap.reader import make_reader
    with path.open('rb') as f:
        return {c.topic: dict(c.metadata) for c in make_reader(f).get_summary().channels.values()}


def assert_graph_bag_is_composed(graph: Path, composed: Path) -> dict:
    """The graph's bag holds, topic by topic and message by message, the composed runner's
    bytes and metadata; the graph may also have answered the plant's final state (inputs
    stamped t_N), which the runner never asks. Returns the graph's messages per topic."""
    g, g_meta = per_topic(graph)
    c, c_meta = per_topic(composed)
    assert g.keys() == c.keys() and g_meta == c_meta
    assert channel_metadata(graph) == channel_metadata(composed)
    for topic in c:
        assert g[topic][:len(c[topic])] == c[topic], topic
        assert len(g[topic]) - len(c[topic]) in (0, 1), topic
    return g


def run_pids(launcher_pid: int) -> list[int]:
    """Processes whose environment names ``launcher_pid`` as their launcher."""
    mark = f'RIG_LAUNCHER_PID={launcher_pid}'.encode()
    pids = []
    for env in Path('/proc').glob('[0-9]*/environ'):
        try:
            if mark in env.read_bytes().split(b'\0'):
                pids.append(int(env.parent.name))
        except OSError:
            pass
    return pids


def node_pid(launcher_pid: int, node: str) -> int:
    """The process of ``node`` (a NODE_MODULES name) in the run of ``launcher_pid``."""
    module = NODE_MODULES[node].encode()
    side = node.rsplit('_', 1)[1].encode() if node.startswith('inverter') else None
    for pid in run_pids(launcher_pid):
        with contextlib.suppress(OSError):
            argv = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
            if module in argv and (side is None or b'side:=' + side in argv):
                return pid
    raise LookupError(f'no process of {node} in the run of launcher {launcher_pid}')


@contextlib.contextmanager
def stepping_launcher(tmp_path: Path, duration_s: float = 60.0, **popen):
    """``python -m ev_rig.graph`` for ``duration_s`` of the route, yielded once its plant
    steps; on exit every process of that run that is still there is killed (only those: by
    their RIG_LAUNCHER_PID). The Popen gets ``shm_before``: Fast DDS's /dev/shm files before
    the launch, and ``run_files()``: those the run's processes have mapped or open now."""
    from ev_common import shm
    shm_before = shm.fastdds_files()
    launcher = subprocess.Popen([sys.executable, '-m', 'ev_rig.graph', '--duration',
                                 str(duration_s), '--out', str(tmp_path / 'g.mcap'),
                                 '--no-analyze'], **popen)
    plant_log = tmp_path / 'g.logs' / 'plant.log'
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (
                plant_log.exists() and 'starting:' in plant_log.read_text()):
            time.sleep(0.2)
        assert 'starting:' in plant_log.read_text()
        launcher.shm_before = shm_before
        launcher.run_files = lambda: shm.files_in_use(pids=run_pids(launcher.pid))
        yield launcher
    finally:
        for pid in run_pids(launcher.pid):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if launcher.poll() is None:
            launcher.kill()


@contextlib.contextmanager
def spinning_node(name: str):
    """An rclpy node of the test process, spun on a thread until the block ends."""
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    rclpy.init()
    node = rclpy.create_node(name)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.05)
                                               for _ in iter(stop.is_set, True)])
    spinner.start()
    try:
        yield node
    finally:
        stop.set()
        spinner.join()
        node.destroy_node()
        rclpy.shutdown()

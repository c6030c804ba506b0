"""What the graph tests share: finding the processes of one launched run (by the
RIG_LAUNCHER_PID the launcher gives its nodes), so a test signals and checks only what it
started."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

#: The module each node process runs (its command line), by the launcher's name for it.
NODE_MODULES = {'plant': 'ev_plant.plant_node', 'recorder': 'ev_rig.graph.recorder_node',
                'driver': 'ev_driver.driver_node',
                'differential': 'ev_controllers.differential_node',
                'inverter_controller_left': 'ev_controllers.inverter_controller_node',
                'inverter_controller_right': 'ev_controllers.inverter_controller_node'}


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

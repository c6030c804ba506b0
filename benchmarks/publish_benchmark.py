"""What one rclpy ``publish_raw`` costs here, by QoS and number of matched readers.

A publisher process sends ``--count`` 600-byte JointState-sized messages as fast as it can to
``--readers`` subscriber processes (each takes them raw in a wait loop), for each publisher QoS:
the rig's PUBLISH_QOS (reliable, transient-local, depth 1000) and a volatile depth-8 one.
Prints microseconds of the publisher's CPU and wall time per publish, and of each reader's CPU
per message taken (process CPU: rclpy's thread and Fast DDS's). No assertion.

    .venv/bin/python benchmarks/publish_benchmark.py [--count 5000] [--readers 1 3]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

TOPIC = '/bench/data'


def reader(qos_name: str, n: int) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    from ev_common.ros import LOOP_QOS, RECORD_QOS
    rclpy.init()
    node = rclpy.create_node(f'reader_{time.monotonic_ns()}')
    got = [0]
    qos = RECORD_QOS if qos_name == 'record' else LOOP_QOS
    node.create_subscription(JointState, TOPIC, lambda _d: got.__setitem__(0, got[0] + 1), qos,
                             raw=True)
    from ev_common.ros import WaitLoop
    loop = WaitLoop(node)
    deadline = time.monotonic() + 120
    while got[0] == 0 and time.monotonic() < deadline:
        loop.spin_once(0.1)
    c0 = time.process_time()          # all threads of the process: rclpy's and Fast DDS's
    while got[0] < n and time.monotonic() < deadline:
        loop.spin_once(0.1)
    print(f'READER_US {(time.process_time() - c0) / max(got[0] - 1, 1) * 1e6:.1f}', flush=True)
    node.destroy_node()
    rclpy.shutdown()


def writer(qos_name: str, n: int, readers: int) -> tuple[float, float]:
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from ev_common.cdr import JointStateEncoder
    from ev_common.ros import PUBLISH_QOS
    from ev_common.topics import PLANT_STATE_CHANNELS
    rclpy.init()
    node = rclpy.create_node('bench_writer')
    qos = PUBLISH_QOS if qos_name == 'transient' else QoSProfile(
        depth=8, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
        durability=DurabilityPolicy.VOLATILE)
    pub = node.create_publisher(JointState, TOPIC, qos)
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < readers and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    enc = JointStateEncoder(PLANT_STATE_CHANNELS, n_position=len(PLANT_STATE_CHANNELS))
    data = enc.encode(0, [0.0] * len(enc.names))
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(n):
        pub.publish(data)
        time.sleep(0)       # let the readers run, as a lockstep would
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return cpu / n * 1e6, wall / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--count', type=int, default=5000)
    ap.add_argument('--readers', type=int, nargs='+', default=[1, 3])
    ap.add_argument('--role', help=argparse.SUPPRESS)
    ap.add_argument('--qos', default='transient', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == 'reader':
        reader(args.qos, args.count)
        return
    print(f'{"publisher QoS":24s} {"readers":>7s} {"CPU us/publish":>15s} '
          f'{"wall us/publish":>16s} {"CPU us/take":>15s}')
    for qos in ('transient', 'volatile'):
        for n_readers in args.readers:
            procs = [subprocess.Popen([sys.executable, __file__, '--role', 'reader', '--qos',
                                       'record' if qos == 'transient' else 'loop',
                                       '--count', str(args.count)], stdout=subprocess.PIPE,
                                      text=True) for _ in range(n_readers)]
            try:
                cpu, wall = writer(qos, args.count, n_readers)
            finally:
                outs = []
                for p in procs:
                    try:
                        outs.append(p.communicate(timeout=60)[0])
                    except subprocess.TimeoutExpired:
                        p.kill()
            reads = [float(o.split('READER_US')[1]) for o in outs if 'READER_US' in o]
            label = 'reliable transient 1000' if qos == 'transient' else 'reliable volatile 8'
            print(f'{label:24s} {n_readers:7d} {cpu:15.1f} {wall:16.1f} '
                  f'{sum(reads) / max(len(reads), 1):15.1f}', flush=True)


if __name__ == '__main__':
    main()

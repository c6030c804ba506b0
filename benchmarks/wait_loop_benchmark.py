"""The rig's WaitLoop (private rclpy wait set) against rclpy's public executors.

A lockstep exchange in miniature: this process publishes a 600-byte message on /bench/ping and
waits for the echo process's answer on /bench/pong, ``--count`` round trips, waiting with

- ``waitloop``: ev_common.ros.WaitLoop (what every rig node uses),
- ``events``: rclpy.experimental.EventsExecutor().spin_once,
- ``single``: rclpy.executors.SingleThreadedExecutor().spin_once.

The echo process always answers through a WaitLoop, so only the waiting side changes. Prints
the wall time and this process's CPU (every thread: rclpy's and Fast DDS's) per round trip,
median of ``--repeat`` runs per waiter. No assertion.

    .venv/bin/python benchmarks/wait_loop_benchmark.py [--count 2000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

PING, PONG = '/bench/ping', '/bench/pong'
WAITERS = ('waitloop', 'events', 'single')


def echo(n: int) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    from ev_common.ros import LOOP_QOS, WaitLoop
    rclpy.init()
    node = rclpy.create_node(f'bench_echo_{time.monotonic_ns()}')
    pub = node.create_publisher(JointState, PONG, LOOP_QOS)
    got = [0]

    def answer(data: bytes) -> None:     # every ping, re-sent ones included
        got[0] += 1
        pub.publish(data)
    node.create_subscription(JointState, PING, answer, LOOP_QOS, raw=True)
    loop = WaitLoop(node)
    deadline = time.monotonic() + 300
    last = time.monotonic()
    # until all came, or (a warm-up message lost to discovery) nothing came for 3 s
    while got[0] < n and time.monotonic() < deadline and time.monotonic() - last < 3.0:
        if loop.spin_once(0.1) or not got[0]:
            last = time.monotonic()
    node.destroy_node()
    rclpy.shutdown()


def ping(waiter: str, n: int) -> tuple[float, float]:
    import rclpy
    from sensor_msgs.msg import JointState

    from ev_common.cdr import JointStateEncoder
    from ev_common.ros import LOOP_QOS, WaitLoop
    from ev_common.topics import PLANT_STATE_CHANNELS
    rclpy.init()
    node = rclpy.create_node('bench_ping')
    pub = node.create_publisher(JointState, PING, LOOP_QOS)
    got = [0]
    node.create_subscription(JointState, PONG, lambda _d: got.__setitem__(0, got[0] + 1),
                             LOOP_QOS, raw=True)
    if waiter == 'waitloop':
        spin_once = WaitLoop(node).spin_once
    else:
        if waiter == 'events':
            from rclpy.experimental import EventsExecutor
            ex = EventsExecutor()
        else:
            ex = rclpy.executors.SingleThreadedExecutor()
        ex.add_node(node)

        def spin_once(timeout: float) -> None:
            ex.spin_once(timeout_sec=timeout)
    deadline = time.monotonic() + 60
    while (pub.get_subscription_count() < 1 or node.count_publishers(PONG) < 1) \
            and time.monotonic() < deadline:
        spin_once(0.05)
    enc = JointStateEncoder(PLANT_STATE_CHANNELS, n_position=len(PLANT_STATE_CHANNELS))
    data = enc.encode(0, [0.0] * len(PLANT_STATE_CHANNELS))
    def trip() -> None:
        # an answer lost to a match not yet complete is asked for again after 1 s
        want = got[0] + 1
        while got[0] < want:
            pub.publish(data)
            t_give_up = time.monotonic() + 1.0
            while got[0] < want and time.monotonic() < t_give_up:
                spin_once(0.1)
            if time.monotonic() > deadline + 240:
                raise SystemExit('no answer from the echo process')
    # warm up: the first exchanges include the last of discovery
    for _ in range(20):
        trip()
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(n):
        trip()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    node.destroy_node()
    rclpy.shutdown()
    return wall / n * 1e6, cpu / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--count', type=int, default=2000)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--role', choices=('echo', 'ping'), help=argparse.SUPPRESS)
    ap.add_argument('--waiter', choices=WAITERS, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role == 'echo':
        echo(args.count + 20)       # stops early once idle: re-sent pings count twice
        return
    if args.role == 'ping':
        wall, cpu = ping(args.waiter, args.count)
        print(f'RESULT {wall:.1f} {cpu:.1f}', flush=True)
        return
    results: dict[str, list[tuple[float, float]]] = {w: [] for w in WAITERS}
    failures = {w: 0 for w in WAITERS}
    for _r in range(args.repeat):
        for waiter in WAITERS:          # interleaved, so that the machine's drift hits all
            e = subprocess.Popen([sys.executable, __file__, '--role', 'echo', '--count',
                                  str(args.count)])
            out = subprocess.run([sys.executable, __file__, '--role', 'ping', '--waiter',
                                  waiter, '--count', str(args.count)],
                                 capture_output=True, text=True, timeout=600)
            e.wait(timeout=60)
            line = [x for x in out.stdout.splitlines() if x.startswith('RESULT')]
            if not line:
                why = (out.stderr.strip().splitlines() or ['no output'])[-1]
                print(f'  {waiter}: failed ({why})', flush=True)
                failures[waiter] += 1
                continue
            wall, cpu = map(float, line[0].split()[1:])
            results[waiter].append((wall, cpu))
    base_wall = statistics.median(w for w, _c in results['waitloop'])
    base_cpu = statistics.median(c for _w, c in results['waitloop'])
    print(f'{args.count} round trips, median of {args.repeat} (us per round trip; ratio to '
          'WaitLoop)')
    print('  waiter     wall     cpu (waiting process)')
    for waiter in WAITERS:
        fails = f'  ({failures[waiter]} of {args.repeat} runs failed)' if failures[waiter] else ''
        if not results[waiter]:
            print(f'  {waiter:9s} no run completed{fails}')
            continue
        wall = statistics.median(w for w, _c in results[waiter])
        cpu = statistics.median(c for _w, c in results[waiter])
        print(f'  {waiter:9s} {wall:7.1f} ({wall / base_wall:4.2f})  {cpu:7.1f} '
              f'({cpu / base_cpu:4.2f}){fails}')


if __name__ == '__main__':
    main()

"""The cost per message of the two MCAP writers the rig could use: the ``mcap`` package's
``Writer`` (the reference implementation) and the rig's lean writer (ev_common.mcap_writer,
behind ev_common.bag.BagWriter), on the recorder's mix of messages (a JointState of the wheels
per tick, ~330 bytes) with zstd chunks of 4 MiB, written to a file.

    python benchmarks/mcap_writer.py [--messages 200000]

Prints microseconds per message (median of 3) and, against the budgets, the share of each:
the graph's recorder takes ~4 300 messages per wall second on WLTC (1.22x real time,
benchmarks/wltc_graph.py), the composed runner writes 3 messages per tick at ~10x real time
(~30 000 per second). No test asserts on these figures.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

RECORDER_MESSAGES_PER_S = 4300.0
RUNNER_MESSAGES_PER_S = 30000.0


def _payload() -> bytes:
    from ev_common import messages
    enc = messages.wheels_encoder() if hasattr(messages, 'wheels_encoder') else None
    if enc is not None:
        return enc.encode(0, (), [1.0] * 4, [2.0] * 4)
    from ev_common.cdr import JointStateEncoder
    return JointStateEncoder(('fl', 'fr', 'rl', 'rr'), '', 0, 4, 4).encode(
        0, (), [1.0] * 4, [2.0] * 4)


def lean(path: Path, n: int, data: bytes) -> float:
    from ev_common.bag import BagWriter
    from ev_common.topics import TOPICS
    t0 = time.perf_counter()
    with BagWriter(path, TOPICS, {}) as bag:
        for k in range(n):
            bag.write('/plant/wheels', k * 1_000_000, data)
    return time.perf_counter() - t0


def reference(path: Path, n: int, data: bytes) -> float:
    from mcap.writer import CompressionType, Writer

    from ev_common import rosbag2
    from ev_common.bag import _share_dirs, message_definition
    from ev_common.topics import TOPICS
    t0 = time.perf_counter()
    with path.open('wb') as f:
        w = Writer(f, chunk_size=4 * 1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile='ros2', library='bench')
        sid = {}
        cid = {}
        for t in TOPICS:
            if t.type not in sid:
                sid[t.type] = w.register_schema(t.type, 'ros2msg',
                                                message_definition(t.type).encode())
            cid[t.name] = w.register_channel(t.name, 'cdr', sid[t.type],
                                             rosbag2.channel_metadata(t, _share_dirs()))
        c = cid['/plant/wheels']
        for k in range(n):
            w.add_message(c, k * 1_000_000, data, k * 1_000_000, sequence=k + 1)
        w.finish()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--messages', type=int, default=200_000)
    n = ap.parse_args().messages
    data = _payload()
    with tempfile.TemporaryDirectory() as d:
        for name, fn in (('lean (ev_common.mcap_writer)', lean),
                         ('mcap package Writer', reference)):
            us = statistics.median(fn(Path(d) / f'{k}.mcap', n, data) for k in range(3)) \
                / n * 1e6
            print(f'{name:30s} {us:6.2f} us/message; recorder budget share '
                  f'{us * 1e-6 * RECORDER_MESSAGES_PER_S:6.1%}, composed runner '
                  f'{us * 1e-6 * RUNNER_MESSAGES_PER_S:6.1%} ({len(data)} B messages)')


if __name__ == '__main__':
    main()

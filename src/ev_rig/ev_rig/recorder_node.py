"""Recorder node: writes every rig topic to MCAP and checks the recording is complete.

Subscribes to every topic of the contract (ev_common.topics) raw, reliable, keep-all, and
writes each message with its stamp as log time (the samples, which have no header, get the
end of their tick: first row's time + rows x Ts); a repeated step's re-sent answer (same
topic, stamp and bytes) is written once through the same writer as the composed
runner (profile ros2, cdr, ros2msg schemas; the run's parameters as metadata). On shutdown
(Ctrl-C / SIGTERM from the launcher) it closes the bag and checks completeness: every topic
must have one message per tick, consecutive, up to the last /clock. A gap or a short topic is
an error (exit 3) that names the topics and the first missing stamp, rather than a short bag
passing as a good one.

Parameters: ``bag`` (path), ``compression``, ``route``, ``plant_params_file``,
``controllers_file`` (the metadata), ``recording`` and ``sample_windows_s`` (the recording
profile: which ticks' /plant/samples are written; all are still received and checked),
``delay_per_message_s`` (a test hook that makes the recorder deliberately slow).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ev_common.bag import BagWriter
from ev_common.cdr import decode_float64_multi_array
from ev_common.ros import (
    RECORD_QOS,
    NodeFault,
    StopFlag,
    WaitLoop,
    declare,
    run_node,
    stamp_ns,
)
from ev_common.topics import CLOCK, CLOCK_TOPIC, MULTI_ARRAY, SWITCHING_MODE_TOPICS, TOPICS
from ev_rig.scenario import Scenario, resolve, sample_ticks

_TYPES = {CLOCK: Clock, MULTI_ARRAY: Float64MultiArray}
#: Topics the plant publishes once more than the others (its initial state at t_0).
PLANT_FIRST = ('/clock', '/plant/wheels', '/plant/state')


def samples_stamp_ns(data: bytes) -> int:
    dims, rows = decode_float64_multi_array(data)
    t0 = rows[0, 0]
    ts = rows[1, 0] - t0 if rows.shape[0] > 1 else 0.0
    return int(round((t0 + rows.shape[0] * ts) * 1e9))


#: Topics stamped at the start of each tick (t_0 .. t_N-1, and t_N if the graph answered the
#: plant's final state) and the plant's tick outputs (t_1 .. t_N); the rest is PLANT_FIRST.
INPUT_TOPICS = ('/driver/command', '/differential/wheel_speed_reference',
                '/inverter/left/command', '/inverter/right/command')


def completeness(stamps: dict[str, list[int]], tc_ns: int, n_expected: int) -> list[str]:
    """What is missing from a recording of a run of ``n_expected`` ticks (empty: complete)."""
    clock = stamps.get(CLOCK_TOPIC, [])
    if not clock:
        return ['no /clock was recorded']
    n = max(clock) // tc_ns
    problems = []
    if n < n_expected:
        problems.append(f'the recording ends at t = {n * tc_ns * 1e-9:.6f} s of '
                        f'{n_expected * tc_ns * 1e-9:.6f} s (the run stopped early, or the '
                        'recorder lost the rest)')
    for topic in (t.name for t in TOPICS if t.name not in SWITCHING_MODE_TOPICS):
        got = sorted(set(stamps.get(topic, [])))
        first = tc_ns if topic not in PLANT_FIRST and topic not in INPUT_TOPICS else 0
        # inputs run to t_N-1, t_N (the graph answered the final state) or, in a run that
        # stopped early, t_N+1 (the driver's preview)
        ends = (n - 1, n, n + 1) if topic in INPUT_TOPICS else (n,)
        if not any(got == list(range(first, e * tc_ns + 1, tc_ns)) for e in ends):
            want = set(range(first, n * tc_ns + 1, tc_ns))
            missing = sorted(want - set(got))
            where = f' (first missing at {missing[0] * 1e-9:.6f} s)' if missing else ''
            problems.append(f'{topic}: {len(got)} of {len(want)} ticks{where}')
    return problems


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recorder')
        bag = declare(self, 'bag', 'out/graph.mcap', 'MCAP file to write')
        compression = declare(self, 'compression', 'zstd', 'zstd, lz4 or none')
        route = declare(self, 'route', 'paper_route', 'the route, for the bag metadata')
        plant_file = declare(self, 'plant_params_file', '', 'plant.yaml of the run (metadata)')
        ctl_file = declare(self, 'controllers_file', '', 'controllers.yaml of the run')
        duration = declare(self, 'duration_s', 20.0, 'the run duration (metadata)')
        self.delay_s = declare(self, 'delay_per_message_s', 0.0,
                               'test hook: sleep this long per message (a slow recorder)')
        mechanics = declare(self, 'mechanics', '', 'mechanics override of the run (metadata)')
        torque = declare(self, 'torque_controller', '', 'torque controller override (metadata)')
        speed = declare(self, 'speed_controller', '', 'speed controller override (metadata)')
        master = declare(self, 'master_strategy', '', 'master strategy override (metadata)')
        name = declare(self, 'scenario_name', '', 'the scenario\'s name (metadata)')
        description = declare(self, 'scenario_description', '',
                              'the scenario\'s description (metadata)')
        recording = declare(self, 'recording', 'auto',
                            'which ticks\' /plant/samples to keep: full, windows, ticks, auto '
                            '(ev_rig.scenario.RECORDING)')
        windows = declare(self, 'sample_windows_s', [-1.0],
                          'windows of the windows profile as [start0, end0, start1, ...] (s); '
                          '[-1.0]: the default windows')
        pairs = () if list(windows) == [-1.0] else tuple(zip(windows[0::2], windows[1::2]))
        scenario = resolve(Scenario(route=route, mechanics=mechanics or None,
                                    torque_controller=torque or None,
                                    speed_controller=speed or None,
                                    master_strategy=master or None, name=name,
                                    description=description,
                                    duration_s=duration, plant_params_file=plant_file or None,
                                    controllers_file=ctl_file or None, recording=recording,
                                    sample_windows_s=pairs))
        # samples outside the profile's ticks are received (and checked for completeness)
        # but not written
        self.keep_samples = sample_ticks(scenario)
        self.tc_ns = int(round(scenario.plant.sim.tc_s * 1e9))
        self.n_expected = scenario.n_ticks
        self.bag = BagWriter(Path(bag), TOPICS, scenario.metadata(), compression=compression)
        self.stamps: dict[str, list[int]] = {t.name: [] for t in TOPICS}
        self.resent = 0
        for topic in TOPICS:
            msg_type = _TYPES.get(topic.type, JointState)
            self.create_subscription(msg_type, topic.name, self._writer(topic.name),
                                     RECORD_QOS, raw=True)

    def _writer(self, topic: str):
        samples = topic == '/plant/samples'
        inputs = topic in INPUT_TOPICS

        recent: dict[int, bytes] = {}

        def cb(data: bytes) -> None:
            t_ns = samples_stamp_ns(data) if samples else stamp_ns(data)
            if recent.get(t_ns) == data:
                # a repeated step's re-sent answer: the same message again, recorded once
                self.resent += 1
                return
            recent[t_ns] = data
            if len(recent) > 8:
                del recent[min(recent)]
            if inputs and t_ns > self.n_expected * self.tc_ns:
                return          # the driver's preview of a tick after the run's last
            k = t_ns // self.tc_ns - 1          # samples are stamped at their tick's end
            if not samples or (0 <= k < len(self.keep_samples) and self.keep_samples[k]):
                self.bag.write(topic, t_ns, data)
            self.stamps[topic].append(t_ns)
            if self.delay_s:
                time.sleep(self.delay_s)
        return cb

    def drain(self, quiet_s: float = 0.5, limit_s: float = 5.0) -> None:
        """Take what is still queued (the run just ended): until nothing came for quiet_s."""
        loop = WaitLoop(self)
        end = time.monotonic() + limit_s
        last = time.monotonic()
        count = sum(map(len, self.stamps.values()))
        while time.monotonic() < end and time.monotonic() - last < quiet_s:
            loop.spin_once(0.05)
            now_count = sum(map(len, self.stamps.values()))
            if now_count != count:
                count, last = now_count, time.monotonic()

    def close(self) -> None:
        path = self.bag.close()
        problems = completeness(self.stamps, self.tc_ns, self.n_expected)
        if problems:
            raise NodeFault('recorder: the recording is incomplete (data was lost): '
                            + '; '.join(problems) + f'. Bag: {path}')
        n = len(self.stamps[CLOCK_TOPIC])
        print(f'recorder: {path}: complete, {n} clock ticks, '
              f'{sum(len(v) for v in self.stamps.values())} messages ({self.resent} re-sent '
              'duplicates of repeated steps not written twice)', file=sys.stderr)


def main() -> None:
    stop = StopFlag()

    def spin(node: RecorderNode) -> None:
        WaitLoop(node).spin(stop)
        node.drain()

    sys.exit(run_node(RecorderNode, spin, own_signals=stop))


if __name__ == '__main__':
    main()

"""Recorder node: writes every rig topic to MCAP and checks the recording is complete.

Subscribes to every topic of the contract (ev_common.topics) raw, reliable, keep-all, but
for the loop's (``relay``, the default: the plant passes the messages of the loop it published
and used on /plant/exchange, once per vehicle period, and the recorder writes each on its own
topic, as if it had read it there), and
writes each message with its stamp as log time (the samples, which have no header, get the
end of their vehicle period: first row's time + rows x Ts); a repeated step's re-sent answer (same
topic, stamp and bytes) is written once through the same writer as the composed
runner (profile ros2, cdr, ros2msg schemas; the run's parameters as metadata). On shutdown
(Ctrl-C / SIGTERM from the launcher) it closes the bag and checks completeness: every topic
must have one message per step of its schedule (ev_common.topics.SCHEDULES: per tick or per
vehicle period), consecutive, up to the last /plant/wheels. A gap or a short topic is an error
(exit 3) that names the topics and the first missing stamp, rather than a short bag passing as
a good one.

Parameters: ``bag`` (path), ``compression``, ``route``, ``plant_params_file``,
``controllers_file``, ``controller_overlays`` (the metadata), ``recording`` and
``sample_windows_s`` (the recording profile: which vehicle periods' /plant/samples are
written; all are still received and checked), ``relay`` (as the plant's),
``delay_per_message_s`` (a test hook that makes the recorder deliberately slow).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import yaml
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile

from ev_common.bag import BagWriter, ends_early, mark_recording
from ev_common.cdr import decode_float64_multi_array, decode_relay
from ev_common.config import ConfigError
from ev_common.ros import (
    RECORD_QOS,
    NodeFault,
    StopFlag,
    WaitLoop,
    declare,
    message_class,
    run_node,
    stamp_ns,
)
from ev_common.topics import (
    EXCHANGE_TOPIC,
    PLANT_STATE_TOPIC,
    RELAYED_TOPICS,
    SAMPLES_TOPIC,
    SWITCHING_MODE_TOPICS,
    TOPICS,
    WHEELS_TOPIC,
)
from ev_rig.compose.scenario import Scenario, resolve, sample_blocks


def samples_stamp_ns(data: bytes, ts_s: float) -> int:
    """/plant/samples has no header: the end of its last switching period."""
    _dims, rows = decode_float64_multi_array(data)
    return int(round((rows[-1, 0] + ts_s) * 1e9))


def state_stamp_ns(data: bytes) -> int:
    """/plant/state has no header: its last row's time (the end of its last tick)."""
    _dims, rows = decode_float64_multi_array(data)
    return int(round(rows[-1, 0] * 1e9))


#: Topics stamped at the start of their step (t_0 .. the last step, and the one after it if
#: the graph answered the plant's final output).
INPUT_TOPICS = tuple(t.name for t in TOPICS if t.schedule.endswith('_input'))


class StampTrack:
    """What arrived of one topic, in memory that does not grow with the run: the count of
    distinct stamps, the first and the last, and the gaps between them (a run's stamps are
    one per tick, so a complete topic has none). Stamps normally arrive in order (one reliable
    publisher); a late one fills its gap, a repeated one counts once. At most ``MAX_GAPS``
    gaps are kept; beyond that the topic is reported as having more."""

    MAX_GAPS = 64

    def __init__(self, step_ns: int) -> None:
        self.step_ns = step_ns
        self.count = 0
        self.first: int | None = None
        self.last: int | None = None
        #: [start, end] of each run of missing stamps, in order
        self.gaps: list[list[int]] = []
        self.overflow = False

    def add(self, t_ns: int) -> None:
        step = self.step_ns
        if self.last is None:
            self.first = self.last = t_ns
            self.count = 1
        elif t_ns > self.last:
            if t_ns > self.last + step:
                self._add_gap(self.last + step, t_ns - step)
            self.last = t_ns
            self.count += 1
        elif t_ns < self.first:
            if t_ns < self.first - step:
                self._add_gap(t_ns + step, self.first - step, front=True)
            self.first = t_ns
            self.count += 1
        else:
            for k, (a, b) in enumerate(self.gaps):
                if a <= t_ns <= b:
                    self.count += 1
                    if a == b:
                        del self.gaps[k]
                    elif t_ns == a:
                        self.gaps[k][0] = a + step
                    elif t_ns == b:
                        self.gaps[k][1] = b - step
                    else:
                        self.gaps[k:k + 1] = [[a, t_ns - step], [t_ns + step, b]]
                    break
            # else: a stamp seen before (counted once), or one off the tick grid

    def _add_gap(self, a: int, b: int, front: bool = False) -> None:
        if len(self.gaps) >= self.MAX_GAPS:
            self.overflow = True
            return
        if front:
            self.gaps.insert(0, [a, b])
        else:
            self.gaps.append([a, b])

    def is_run(self, first: int, last: int) -> bool:
        """Every stamp first, first + step, .., last and nothing else."""
        return (self.first == first and self.last == last and not self.gaps
                and not self.overflow and self.count == (last - first) // self.step_ns + 1)

    def first_missing(self, first: int, last: int) -> int | None:
        """The first stamp of first .. last (on the step grid) that did not arrive."""
        if self.first is None or self.first > first:
            return first
        for a, b in self.gaps:
            if b >= first and a <= last:
                return max(a, first)
        if self.last is not None and self.last < last:
            return self.last + self.step_ns
        return None

    def within(self, first: int, last: int) -> int:
        """How many of first .. last arrived (gaps and ends taken off)."""
        if self.first is None:
            return 0
        lo, hi = max(first, self.first), min(last, self.last)
        if hi < lo:
            return 0
        n = (hi - lo) // self.step_ns + 1
        for a, b in self.gaps:
            a, b = max(a, lo), min(b, hi)
            if b >= a:
                n -= (b - a) // self.step_ns + 1
        return n


def completeness(stamps: dict[str, StampTrack | list[int]], tc_ns: int, tv_ns: int,
                 n_expected: int) -> list[str]:
    """What is missing from a recording of a run of ``n_expected`` ticks of ``tc_ns``, with
    vehicle periods of ``tv_ns`` (empty: complete), each topic against its schedule
    (ev_common.topics.SCHEDULES). ``stamps``: per topic a StampTrack, or the list of its
    stamps (tests)."""
    tracks = {}
    for t in TOPICS:
        value = stamps.get(t.name, [])
        step = tv_ns if t.schedule.startswith('vehicle') else tc_ns
        if isinstance(value, StampTrack):
            tracks[t.name] = value
        else:
            tracks[t.name] = StampTrack(step)
            for t_ns in value:
                tracks[t.name].add(t_ns)
    wheels = tracks[WHEELS_TOPIC]
    if wheels.last is None:
        return [f'no {WHEELS_TOPIC} was recorded']
    n = wheels.last // tc_ns                    # the ticks the plant advanced
    problems = []
    if n < n_expected:
        problems.append(ends_early(n * tc_ns * 1e-9, n_expected * tc_ns * 1e-9,
                                   'the run stopped early, or the recorder lost the rest'))
    for topic in (t for t in TOPICS if t.name not in SWITCHING_MODE_TOPICS):
        track = tracks[topic.name]
        step = track.step_ns
        last_step = n * tc_ns // step           # vehicle periods: those begun by t_n
        first = step if topic.schedule.endswith('_output') else 0
        # inputs run to the last step, the next (the graph answered the final output) or,
        # in a run that stopped early, one more (the driver's preview)
        ends = ((last_step - 1, last_step, last_step + 1) if topic.schedule.endswith('_input')
                else (last_step,))
        if not any(track.is_run(first, e * step) for e in ends):
            last = last_step * step
            want = (last - first) // step + 1
            missing = track.first_missing(first, last)
            where = f' (first missing at {missing * 1e-9:.6f} s)' if missing is not None else ''
            unit = 'vehicle periods' if step == tv_ns and tv_ns != tc_ns else 'ticks'
            problems.append(f'{topic.name}: {track.within(first, last)} of {want} {unit}'
                            f'{where}')
    return problems


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recorder')
        bag = declare(self, 'bag', 'out/graph.mcap', 'MCAP file to write')
        compression = declare(self, 'compression', 'zstd', 'zstd, lz4 or none')
        route = declare(self, 'route', 'paper_route', 'the route, for the bag metadata')
        plant_file = declare(self, 'plant_params_file', '', 'plant.yaml of the run (metadata)')
        ctl_file = declare(self, 'controllers_file', '', 'controllers.yaml of the run')
        ctl_overlays = declare(self, 'controller_overlays', '',
                               'controller files layered over those of the run (metadata)')
        duration = declare(self, 'duration_s', 20.0, 'the run duration (metadata)')
        self.real_time = declare(self, 'real_time', False,
                                 'the run is paced at real time (metadata rig.pacing)')
        self.pacing_report_file = declare(
            self, 'pacing_report_file', '',
            'the plant\'s lateness figures (JSON), read at the close into rig.pacing')
        self.real_time_measures = declare(
            self, 'real_time_measures', '',
            'the launcher\'s real-time measures of the run (JSON: asked, priority, refused; '
            'ev_common.realtime), into rig.pacing; empty: none')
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
                            '(ev_rig.compose.scenario.RECORDING)')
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
                                    controllers_file=ctl_file or None,
                                    controller_overlays=ctl_overlays or None, recording=recording,
                                    sample_windows_s=pairs))
        # samples outside the profile's vehicle periods are received (and checked for
        # completeness) but not written
        self.keep_samples = sample_blocks(scenario)
        self.tc_ns = int(round(scenario.plant.sim.tc_s * 1e9))
        self.tv_ns = int(round(scenario.plant.sim.tv_s * 1e9))
        self.ts_s = scenario.plant.sim.ts_s
        self.n_expected = scenario.n_ticks
        # the mcap package's writer: the recorder's budget per message (a DDS take costs far
        # more) leaves room for the reference implementation (BagWriter's docstring)
        self.bag = BagWriter(Path(bag), TOPICS, scenario.metadata(), compression=compression,
                             writer='mcap')
        depth = declare(self, 'history_depth', 0,
                        'the subscriptions\' history: 0 keeps all (reliable, transient local), '
                        'N keeps the last N per topic (a reader that falls N behind loses '
                        'messages, which the completeness check names)')
        live = declare(self, 'live', '', 'stream what is recorded to Foxglove on [HOST:]PORT '
                       '(ev_rig.graph.live; empty: no live view)')
        if live:
            from ev_rig.graph.live import LiveView, parse_live
            try:
                self.bag.tap = LiveView(TOPICS, *parse_live(live))
            except (OSError, ValueError) as exc:
                raise ConfigError(f'node recorder: parameter live: {exc}') from None
            self.get_logger().info(f'live view: {self.bag.tap.url}')
        #: per topic what arrived, in memory flat with the run's length (StampTrack)
        self.stamps = {t.name: StampTrack(self.tv_ns if t.schedule.startswith('vehicle')
                                          else self.tc_ns) for t in TOPICS}
        self.received = 0
        #: the last /plant/state (its pacing_overruns go into the bag's metadata)
        self.last_state: bytes | None = None
        self.resent = 0
        if depth < 0:
            raise ConfigError(f'node recorder: parameter history_depth: {depth} < 0')
        qos = RECORD_QOS if depth == 0 else QoSProfile(
            depth=depth, reliability=RECORD_QOS.reliability,
            history=HistoryPolicy.KEEP_LAST, durability=RECORD_QOS.durability)
        relay = declare(self, 'relay', True,
                        f'read the loop\'s messages from the plant\'s {EXCHANGE_TOPIC}, once '
                        'per vehicle period; false: subscribe to their topics (the plant\'s '
                        'relay parameter must agree)')
        self._writers = {topic.name: self._writer(topic.name) for topic in TOPICS}
        for topic in TOPICS:
            if not (relay and topic.name in RELAYED_TOPICS):
                self.create_subscription(message_class(topic.type), topic.name,
                                         self._writers[topic.name], qos, raw=True)
        if relay:
            from std_msgs.msg import UInt8MultiArray
            self.create_subscription(UInt8MultiArray, EXCHANGE_TOPIC, self._unrelay, qos,
                                     raw=True)

    def _unrelay(self, data: bytes) -> None:
        """Each message of a /plant/exchange, written as its own topic's."""
        try:
            frames = decode_relay(data)
        except ValueError as exc:
            raise NodeFault(f'recorder: a bad {EXCHANGE_TOPIC} message: {exc}') from None
        foreign = [topic for topic, _msg in frames if topic not in RELAYED_TOPICS]
        if foreign:
            # refused whole: none of its messages is written
            raise NodeFault(f'recorder: {EXCHANGE_TOPIC} carries {foreign[0]}, not one of '
                            f'the relayed topics ({", ".join(RELAYED_TOPICS)})')
        for topic, msg in frames:
            self._writers[topic](msg)

    def _writer(self, topic: str):
        samples = topic == SAMPLES_TOPIC
        inputs = topic in INPUT_TOPICS
        state = topic == PLANT_STATE_TOPIC
        ts_s = self.ts_s
        stamp = ((lambda d: samples_stamp_ns(d, ts_s)) if samples else
                 state_stamp_ns if state else stamp_ns)

        recent: dict[int, bytes] = {}

        def cb(data: bytes) -> None:
            t_ns = stamp(data)
            if recent.get(t_ns) == data:
                # a repeated step's re-sent answer: the same message again, recorded once
                self.resent += 1
                return
            recent[t_ns] = data
            if len(recent) > 8:
                del recent[min(recent)]
            if inputs and t_ns > self.n_expected * self.tc_ns:
                return          # the driver's preview of a tick after the run's last
            k = t_ns // self.tv_ns - 1      # samples are stamped at their period's end
            if not samples or (0 <= k < len(self.keep_samples) and self.keep_samples[k]):
                self.bag.write(topic, t_ns, data)
            self.stamps[topic].add(t_ns)
            self.received += 1
            if state:
                self.last_state = data
            if self.delay_s:
                time.sleep(self.delay_s)
        return cb

    def drain(self, quiet_s: float = 0.5, limit_s: float = 5.0) -> None:
        """Take what is still queued (the run just ended): until nothing came for quiet_s."""
        loop = WaitLoop(self)
        end = time.monotonic() + limit_s
        last = time.monotonic()
        count = self.received
        while time.monotonic() < end and time.monotonic() - last < quiet_s:
            loop.spin_once(0.05)
            now_count = self.received
            if now_count != count:
                count, last = now_count, time.monotonic()

    def pacing(self) -> dict[str, object]:
        """rig.pacing: whether the run was paced at real time and how many ticks overran."""
        overruns = 0
        if self.last_state is not None:
            dims, rows = decode_float64_multi_array(self.last_state)
            names = dims[1][0].split(',')
            if 'pacing_overruns' in names:
                overruns = int(rows[-1, names.index('pacing_overruns')])
        # ticks advanced: the /plant/wheels messages after t_0
        out = {'real_time': bool(self.real_time), 'overruns': overruns,
               'ticks': max(0, self.stamps[WHEELS_TOPIC].count - 1)}
        # the plant writes its lateness figures as it finishes; a plant that did not finish
        # wrote none
        report = Path(self.pacing_report_file) if self.pacing_report_file else None
        if self.real_time and report is not None and report.is_file():
            figures = json.loads(report.read_text())
            out['lateness_ms'] = {k: figures[k] for k in ('p50_ms', 'p99_ms', 'p999_ms',
                                                          'max_ms')}
            if 'scheduling' in figures:
                out['plant_scheduling'] = figures['scheduling']
        if self.real_time_measures:
            out['measures'] = json.loads(self.real_time_measures)
        return out

    def close(self) -> None:
        if self.bag.tap is not None:
            self.bag.tap.close()
        pacing = self.pacing()
        self.bag.add_metadata('rig.pacing', {'yaml': yaml.safe_dump(pacing)})
        problems = completeness(self.stamps, self.tc_ns, self.tv_ns, self.n_expected)
        # the bag says itself whether it is whole (ev_rig.analysis refuses it otherwise)
        mark_recording(self.bag, problems)
        path = self.bag.close()
        if problems:
            raise NodeFault('recorder: the recording is incomplete (data was lost): '
                            + '; '.join(problems) + f'. Bag: {path}')
        paced = (f'; paced at real time, {pacing["overruns"]} overrun(s)'
                 if pacing['real_time'] else '')
        print(f'recorder: {path}: complete, {pacing["ticks"]} ticks, '
              f'{self.received} messages ({self.resent} re-sent '
              f'duplicates of repeated steps not written twice){paced}', file=sys.stderr)


def main() -> None:
    stop = StopFlag()

    def spin(node: RecorderNode) -> None:
        WaitLoop(node).spin(stop)
        node.drain()

    sys.exit(run_node(RecorderNode, spin, own_signals=stop))


if __name__ == '__main__':
    main()

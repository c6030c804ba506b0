"""Replay node: republishes a recorded bag on its topics, so that one node can be run against
recorded data.

Messages go out in log-time order with their recorded bytes (stamps included), /clock among
them. Pacing, by parameter:

- ``rate`` > 0: at that multiple of real time (1.0: as recorded);
- ``rate`` = 0: as fast as possible;
- ``await_topic`` set: lockstep with the node under test: after publishing the messages of a
  step (one log time), wait until that node's output on ``await_topic`` for the same stamp
  arrives (``await_timeout_s``), so nothing is lost to a slow subscriber; at the steps the
  recorded run answered (the awaited topic's stamps in the bag; a bag without it: every step
  but a final clock alone, which the multi-rate contract leaves unanswered).

``topics`` (default: all of the bag except ``await_topic``) selects what is republished.
Before the first message it waits until a replayed topic has a subscriber (and the awaited
topic a publisher).
"""
from __future__ import annotations

import sys
import time
from collections import defaultdict

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ev_common.bag import BagError, read_bag, recording_problems
from ev_common.config import ConfigError
from ev_common.ros import (
    LOOP_QOS,
    NodeFault,
    declare,
    message_class,
    publisher,
    run_node,
    stamp_ns,
)
from ev_common.topics import CLOCK_TOPIC, TOPIC_BY_NAME


class ReplayNode(Node):
    def __init__(self) -> None:
        super().__init__('replay')
        path = declare(self, 'bag', '', 'the MCAP bag to replay')
        self.rate = declare(self, 'rate', 0.0, 'real-time factor; 0: as fast as possible')
        self.await_topic = declare(self, 'await_topic', '',
                                   'lockstep: wait for this topic at each step stamp')
        self.await_timeout_s = declare(self, 'await_timeout_s', 5.0,
                                       'how long to wait for the awaited output (s)')
        topics = list(declare(self, 'topics', [''], 'topics to republish (default: all)'))
        accept = declare(self, 'accept_incomplete', False,
                         'replay a bag whose recording is marked incomplete (a failed run)')
        try:
            bag = read_bag(path)
        except BagError as exc:       # bad input: exit 2, as a bad parameter
            raise ConfigError(f'node replay: parameter bag: {exc}') from None
        problems = recording_problems(bag.metadata)
        if problems and not accept:
            raise NodeFault(f'replay: {path}: the recording is incomplete: '
                            f'{"; ".join(problems)} (pass -p accept_incomplete:=true to replay '
                            'what is there)')
        if problems:
            self.get_logger().warning(f'replaying an incomplete recording: '
                                      f'{"; ".join(problems)}')
        topics = [t for t in topics if t] or [t for t in bag.messages if t != self.await_topic]
        unknown = [t for t in topics if t not in bag.messages]
        if unknown:
            raise NodeFault(f'replay: topics {unknown} are not in {path}; it has '
                            f'{sorted(bag.messages)}')
        by_time: dict[int, list] = defaultdict(list)
        self._pubs = {}
        for topic in topics:
            self._pubs[topic] = publisher(self, message_class(bag.types[topic]), topic)
            for t_ns, data in bag.messages[topic]:
                by_time[t_ns].append((topic, data))
        self.steps = sorted(by_time.items())
        self._seen: set[int] = set()
        #: the steps the node under test answers: where the recorded run has the awaited
        #: topic, its stamps; else every step but a last one that only the multi-rate
        #: contract's final clock makes (ev_common.topics.SCHEDULES: a vehicle-rate input
        #: answers the final clock only if the graph did)
        self.answered: set[int] = set()
        if self.await_topic:
            if self.await_topic not in TOPIC_BY_NAME:
                raise ConfigError(f'node replay: parameter await_topic: {self.await_topic!r} is '
                                  f'not a topic of the rig; its topics: '
                                  f'{", ".join(TOPIC_BY_NAME)}')
            self.create_subscription(message_class(TOPIC_BY_NAME[self.await_topic].type),
                                     self.await_topic,
                                     lambda d: self._seen.add(stamp_ns(d)), LOOP_QOS, raw=True)
            if self.await_topic in bag.messages:
                self.answered = {t for t, _d in bag.messages[self.await_topic]}
            else:
                self.answered = {t for t, _m in self.steps}
                final = self.steps[-1] if self.steps else None
                if final and {topic for topic, _d in final[1]} == {CLOCK_TOPIC}:
                    self.answered.discard(final[0])


def spin(node: ReplayNode) -> None:
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 30.0
    while all(p.get_subscription_count() == 0 for p in node._pubs.values()) or (
            node.await_topic and node.count_publishers(node.await_topic) == 0):
        if time.monotonic() > deadline:
            raise NodeFault('replay: after 30 s no subscriber for any replayed topic'
                            + (f' or no publisher on {node.await_topic}'
                               if node.await_topic else ''))
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    t_wall0 = time.monotonic()
    t_sim0 = node.steps[0][0] if node.steps else 0
    for t_ns, msgs in node.steps:
        if node.rate > 0:
            delay = (t_ns - t_sim0) * 1e-9 / node.rate - (time.monotonic() - t_wall0)
            if delay > 0:
                time.sleep(delay)
        for topic, data in msgs:
            node._pubs[topic].publish(data)
        if node.await_topic and t_ns in node.answered:
            end = time.monotonic() + node.await_timeout_s
            while t_ns not in node._seen:
                if time.monotonic() > end:
                    raise NodeFault(f'replay: no {node.await_topic} for t = {t_ns * 1e-9:.6f} '
                                    f's within {node.await_timeout_s:g} s')
                executor.spin_once(timeout_sec=0.01)
        else:
            executor.spin_once(timeout_sec=0.0)
    node.get_logger().info(f'replayed {sum(len(m) for _t, m in node.steps)} messages')


def main() -> None:
    sys.exit(run_node(ReplayNode, spin))


if __name__ == '__main__':
    main()

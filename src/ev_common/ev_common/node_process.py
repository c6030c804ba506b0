"""The contract between a node process and the launcher that starts it, without ROS: the exit
codes, the line that carries a node's exit status in its log, and the parameter that tells it
when the run ends. ev_common.ros (the nodes' helpers) and the launcher both use it, so the
launcher stays free of rclpy; and the faults a test may inject into a node.
"""
import dataclasses
import math
import os
import time
from pathlib import Path

#: Exit codes of a node process. EXIT_STOPPED: stopped by a signal before the run's end (a
#: node that knows the run's end: the plant, and a launched graph's other nodes).
EXIT_OK, EXIT_CONFIG, EXIT_FAULT, EXIT_STOPPED = 0, 2, 3, 4
#: The line a node writes to its log (stderr) with its exit status once its work is done,
#: before it tears ROS down: what the launcher reports if the teardown crashes.
EXIT_STATUS_MARK = 'exit status: '
#: The parameter through which the launcher tells a node when the run ends.
RUN_END_PARAM = 'run_end_s'

#: The parameter through which the launcher gives the plant the file it keeps touching while it
#: makes progress (:class:`Heartbeat`).
HEARTBEAT_PARAM = 'heartbeat_file'


class Heartbeat:
    """A file touched at most every ``every_s`` of wall time by a process that makes progress
    (the plant, from its loops): the launcher stops a run whose plant's file stops changing (a
    frozen or livelocked process cannot say so itself)."""

    def __init__(self, path: str | Path, every_s: float = 0.5) -> None:
        self.path = Path(path)
        self.every_s = every_s
        self._next = 0.0

    def beat(self) -> None:
        now = time.monotonic()
        if now >= self._next:
            self._next = now + self.every_s
            self.path.touch()

    def age_s(self) -> float:
        """Wall seconds since the last beat (since the file was made, before the first)."""
        return time.time() - os.stat(self.path).st_mtime


#: The environment variable that arms a fault in one node process (:class:`InjectedFault`).
FAULT_ENV = 'RIG_FAULT'
FAULT_ACTIONS = ('kill', 'stop', 'delay')
#: The nodes that publish stamped messages, and so can take a fault at a simulated time.
FAULT_NODES = ('plant', 'driver', 'differential', 'inverter_controller_left',
               'inverter_controller_right')


@dataclasses.dataclass(frozen=True)
class InjectedFault:
    """A fault a test injects into one node of a launched graph, at a simulated time: the
    first time the node publishes a message stamped at or after ``at_s`` (s of the run), it

    - ``kill``: dies at once (SIGKILL, as a crash would);
    - ``stop``: freezes (SIGSTOP, as a hung process), until the launcher stops the run (a
      frozen plant, the clock no node can time out on, by the launcher's watchdog:
      :class:`Heartbeat`);
    - ``delay``: sleeps ``delay_s`` once, then publishes (a late message).

    The node itself acts, on its own clock, so the fault lands at the same step whatever the
    host's speed."""

    node: str
    action: str
    at_s: float
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.node not in FAULT_NODES:
            raise ValueError(f'fault: node must be one of {", ".join(FAULT_NODES)}, '
                             f'got {self.node!r}')
        if self.action not in FAULT_ACTIONS:
            raise ValueError(f'fault: action must be one of {", ".join(FAULT_ACTIONS)}, '
                             f'got {self.action!r}')
        if not (math.isfinite(self.at_s) and self.at_s >= 0.0):
            raise ValueError(f'fault: at_s must be a time >= 0 s, got {self.at_s!r}')
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0.0) or (
                (self.action == 'delay') != (self.delay_s > 0.0)):
            raise ValueError('fault: delay_s must be > 0 s for a delay and 0 otherwise, got '
                             f'{self.delay_s!r} for {self.action}')

    def encode(self) -> str:
        """The value of :data:`FAULT_ENV` that arms it."""
        return f'{self.node}:{self.action}:{self.at_s!r}:{self.delay_s!r}'

    @classmethod
    def decode(cls, text: str) -> 'InjectedFault':
        node, action, at_s, delay_s = text.split(':')
        return cls(node, action, float(at_s), float(delay_s))

"""The contract between a node process and the launcher that starts it, without ROS: the exit
codes, the line that carries a node's exit status in its log, and the parameter that tells it
when the run ends. ev_common.ros (the nodes' helpers) and the launcher both use it, so the
launcher stays free of rclpy; and the faults a test may inject into a node.
"""
import dataclasses
import math

#: Exit codes of a node process. EXIT_STOPPED: stopped by a signal before the run's end (a
#: node that knows the run's end: the plant, and a launched graph's other nodes).
EXIT_OK, EXIT_CONFIG, EXIT_FAULT, EXIT_STOPPED = 0, 2, 3, 4
#: The line a node writes to its log (stderr) with its exit status once its work is done,
#: before it tears ROS down: what the launcher reports if the teardown crashes.
EXIT_STATUS_MARK = 'exit status: '
#: The parameter through which the launcher tells a node when the run ends.
RUN_END_PARAM = 'run_end_s'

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
    - ``stop``: freezes (SIGSTOP, as a hung process), until the launcher stops the run;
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
        if self.node == 'plant' and self.action == 'stop':
            # the plant is the run's clock: frozen, it leaves no one a step to miss
            raise ValueError('fault: the plant cannot be stopped (it is the clock the other '
                             'nodes would miss it by); kill or delay it')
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

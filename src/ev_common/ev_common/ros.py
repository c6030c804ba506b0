"""What every rig node shares: QoS, parameter loading, matching, and the Jazzy main pattern.

The nodes are thin adapters (message in, core call, message out). They publish the contract's
CDR bytes (ev_common.messages) as serialized messages and subscribe raw, so a node's output is
byte for byte what the composed runner records, and no time goes to building rclpy messages.
"""
from __future__ import annotations

import importlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from ev_common import realtime, shm
from ev_common.config import ConfigError, check_sections, from_mapping
from ev_common.node_process import (
    EXIT_CONFIG,
    EXIT_FAULT,
    EXIT_OK,
    EXIT_STATUS_MARK,
    EXIT_STOPPED,
    FAULT_ENV,
    RUN_END_PARAM,
    InjectedFault,
)
from ev_common.plugins import ControllerFault
from ev_common.topics import BYTE_ARRAY, GRAPH_TOPIC_BY_NAME, MULTI_ARRAY, PUBLISHER_QOS

#: Inside the lockstep loop at most two messages per topic are in flight (the driver previews
#: one tick); a little depth keeps both.
LOOP_QOS = QoSProfile(depth=8, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: Publishers keep a deep, transient-local history (ev_common.topics.PUBLISHER_QOS, what every
#: bag records as the topics' offered QoS), so that a recorder outside the loop that falls
#: behind for a while, or whose match with a publisher completes only after that publisher's
#: first messages (discovery is not symmetric in time under load), still gets every message
#: (it checks completeness at the end). The loop's own subscriptions are volatile, so a late
#: match there never replays old steps into the loop.
PUBLISH_QOS = QoSProfile(depth=PUBLISHER_QOS.depth,
                         reliability=ReliabilityPolicy[PUBLISHER_QOS.reliability.upper()],
                         history=HistoryPolicy[PUBLISHER_QOS.history.upper()],
                         durability=DurabilityPolicy[PUBLISHER_QOS.durability.upper()],
                         liveliness=LivelinessPolicy[PUBLISHER_QOS.liveliness.upper()])
RECORD_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_ALL,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Parameters every rclpy node declares itself (not part of a rig parameter set).
_ROS_BUILTIN_PARAMS = ('use_sim_time', 'start_type_description_service')


def message_class(type_name: str) -> type:
    """The rclpy message class of an interface name (``sensor_msgs/msg/JointState``, a topic's
    type in ev_common.topics or a bag's schema name)."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class NodeFault(RuntimeError):
    """The run cannot go on (a missing node, a bad message); the node exits with EXIT_FAULT."""


def unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    """{'motor.r_s_ohm': 1} -> {'motor': {'r_s_ohm': 1}} (ROS flattens nested parameters)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        parts = key.split('.')
        d = out
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = list(value) if isinstance(value, (list, tuple)) else value
    return out


def load_node_params(node: Node, cls: type, exclude: tuple[str, ...] = ()) -> Any:
    """Build ``cls`` strictly from the node's parameter overrides (its --params-file section):
    an unknown, missing or mistyped key raises ConfigError naming it, as for the runner."""
    flat = {name: p.value for name, p in node.get_parameters_by_prefix('').items()
            if name not in exclude and name not in _ROS_BUILTIN_PARAMS
            and not name.startswith('qos_overrides.')}
    try:
        return from_mapping(cls, unflatten(flat))
    except ConfigError as exc:
        files = ' + '.join(params_files_of(sys.argv))
        where = f' (--params-file {files}, and -p overrides)' if files else ''
        raise ConfigError(f'node {node.get_name()}{where}: {exc}') from None


def declare(node: Node, name: str, default: Any, description: str) -> Any:
    """Declare a node-level parameter with its description and return its value."""
    from rcl_interfaces.msg import ParameterDescriptor
    if node.has_parameter(name):
        return node.get_parameter(name).value
    return node.declare_parameter(name, default, ParameterDescriptor(description=description)
                                  ).value


class RunEnd:
    """When a node's part of the run is done, so that a node stopped before that never exits
    0 (run_node asks ``node.unfinished()`` when a signal stops it).

    The launcher passes the run's end as ``run_end_s``; 0 (a node started by hand) means not
    known, and then a signal is the normal end. A node serves stamps up to the run's last
    step: its part is done once it has served ``run_end_s - period_s`` (its own period)."""

    def __init__(self, node: Node, period_s: float) -> None:
        end_s = declare(node, RUN_END_PARAM, 0.0,
                        'the run\'s end (s), from the launcher: stopped before serving its '
                        'last step the node exits 4 and says so (0: not known)')
        self.end_ns = int(round(end_s * 1e9))
        self.last_ns = int(round((end_s - period_s) * 1e9))

    def unfinished(self, served_ns: int | None) -> str | None:
        """Why the run is not done for this node, or None."""
        if self.end_ns <= 0 or (served_ns is not None and served_ns >= self.last_ns):
            return None
        at = 'before its first step' if served_ns is None else \
            f'having served t = {served_ns * 1e-9:.6f} s'
        return f'{at}, of a run to {self.end_ns * 1e-9:g} s'


class NodeStats:
    """What this node process did, for the benchmarks (printed at exit by :func:`run_node`):
    messages published and taken (the DDS cost is per message), CPU and peak memory."""

    published = 0
    taken = 0

    @classmethod
    def line(cls) -> str:
        import resource
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return (f'stats: cpu_s={usage.ru_utime + usage.ru_stime:.3f} '
                f'peak_rss_mb={usage.ru_maxrss / 1024:.1f} published={cls.published} '
                f'taken={cls.taken}')


def _armed_fault() -> InjectedFault | None:
    """The fault the launcher armed in this process (ev_common.node_process), or None."""
    text = os.environ.get(FAULT_ENV)
    return InjectedFault.decode(text) if text else None


class CountingPublisher:
    """An rclpy publisher that counts what it publishes (NodeStats), and carries out a fault
    a test injected into this node (:class:`InjectedFault`) when its first message stamped
    at or after the fault's time goes out."""

    fault: InjectedFault | None = _armed_fault()

    def __init__(self, pub, stamped: bool = True) -> None:
        self._pub = pub
        #: whether the messages start with a stamp (a header or a clock); a multi-array's
        #: (/plant/state, /plant/samples, /plant/exchange) do not, and never carry out a
        #: fault
        self._stamped = stamped
        self.wait_for_all_acked = pub.wait_for_all_acked
        self.get_subscription_count = pub.get_subscription_count

    def publish(self, data) -> None:
        NodeStats.published += 1
        if CountingPublisher.fault is not None and self._stamped and isinstance(data, bytes) \
                and not self._inject(data):
            return
        self._pub.publish(data)

    @staticmethod
    def _inject(data: bytes) -> bool:
        """Carry out the armed fault if ``data`` is due for it; whether to publish ``data``."""
        fault = CountingPublisher.fault
        if stamp_ns(data) < int(round(fault.at_s * 1e9)):
            return True
        CountingPublisher.fault = None          # once
        print(f'injected fault: {fault.action} at t = {stamp_ns(data) * 1e-9:.6f} s',
              file=sys.stderr, flush=True)
        if fault.action == 'delay':
            time.sleep(fault.delay_s)
            return True
        os.kill(os.getpid(), signal.SIGKILL if fault.action == 'kill' else signal.SIGSTOP)
        # continued: only the launcher does that, as it stops the run (its SIGINT may already
        # have shut ROS down), so the message the node froze on is never sent
        return False


def publisher(node: Node, msg_type: type, topic: str,
              qos: QoSProfile = PUBLISH_QOS) -> CountingPublisher:
    """A publisher of the rig's (PUBLISH_QOS unless told), counted in NodeStats."""
    known = GRAPH_TOPIC_BY_NAME.get(topic)
    return CountingPublisher(node.create_publisher(msg_type, topic, qos),
                             stamped=known is None or known.type not in (MULTI_ARRAY,
                                                                         BYTE_ARRAY))


class WaitLoop:
    """A lean wait loop over a node's raw subscriptions, in place of an executor.

    The default executor rebuilds its wait set and walks generators, tasks and guard
    conditions for every message (~0.1 ms of Python per callback here); this loop keeps one
    rcl wait set, waits, and takes the next message of every ready subscription straight into
    its callback. The rig's nodes have raw subscriptions only (no timers, services or
    actions), which is all it handles. A shut-down context (Ctrl-C, SIGTERM) ends
    :meth:`spin` with ExternalShutdownException, as rclpy.spin would.
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self._subs = [(s.handle, s.msg_type, s.callback) for s in node.subscriptions]
        if not all(s.raw for s in node.subscriptions):
            raise ValueError('WaitLoop handles raw subscriptions only')
        self._context = node.context
        with self._context.handle:
            self._ws = _rclpy.WaitSet(len(self._subs), 0, 0, 0, 0, 0, self._context.handle)

    def spin_once(self, timeout_s: float) -> int:
        """Wait up to ``timeout_s`` and run the callbacks of everything that came; returns how
        many messages were handled."""
        if not self._context.ok():
            raise ExternalShutdownException()
        ws = self._ws
        ws.clear_entities()
        for handle, _t, _cb in self._subs:
            ws.add_subscription(handle)
        ws.wait(int(timeout_s * 1e9))
        ready = ws.get_ready_entities('subscription')
        n = 0
        if ready:
            # one message per ready subscription per call, so that a caller's stop flag is
            # seen between messages even when a slow node has a long queue
            for handle, msg_type, cb in self._subs:
                if handle.pointer in ready:
                    info = handle.take_message(msg_type, True)
                    if info is not None:
                        cb(info[0])
                        n += 1
            NodeStats.taken += n
        return n

    def spin(self, stop: 'StopFlag | None' = None) -> None:
        while stop is None or not stop.set:
            self.spin_once(0.1)


class StopFlag:
    """Set by SIGINT / SIGTERM for a node that handles its own shutdown (``own_signals``)."""

    def __init__(self) -> None:
        self.set = False


def die_with_launcher() -> None:
    """A node started by the graph launcher (RIG_LAUNCHER_PID in its environment) gets SIGTERM
    when its parent dies, however it dies (kill -9 included: Linux's PR_SET_PDEATHSIG), so no
    process of a run outlives the launcher; if the launcher is already gone, exit now."""
    launcher = os.environ.get('RIG_LAUNCHER_PID')
    if not launcher or not sys.platform.startswith('linux'):
        return
    import ctypes
    import signal
    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
    try:
        os.kill(int(launcher), 0)
    except ProcessLookupError:
        sys.exit(f'fault: the launcher (pid {launcher}) is gone; not starting')
    except (PermissionError, ValueError):
        pass


def clean_up_after_launcher() -> list[str]:
    """Where this node's launcher is gone (killed, so it could not clean up): remove the
    run's Fast DDS files that no process uses any more (ev_common.shm; the launcher's
    snapshot names what was there before the run). Called once this node's participant is
    destroyed, so the last node of the run to exit finds all of them unused. Returns the
    names removed."""
    launcher, before = os.environ.get('RIG_LAUNCHER_PID'), os.environ.get(shm.BEFORE_ENV)
    if not launcher or not before or str(os.getppid()) == launcher:
        return []
    try:
        names = set(Path(before).read_text().split())
    except OSError:
        return []       # the snapshot is gone with its folder: nothing to compare with
    return shm.remove_stale(names)


def _init(own_signals: StopFlag | None) -> None:
    """rclpy.init, with rclpy's signal handlers replaced by ``own_signals`` where given."""
    if own_signals is None:
        rclpy.init(args=sys.argv)
        return
    import signal

    from rclpy.signals import SignalHandlerOptions

    def stop(_sig, _frame) -> None:
        own_signals.set = True
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


def params_files_of(argv: list[str]) -> list[str]:
    """The ``--params-file`` arguments of a node's command line, in order."""
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']


def run_node(make: Callable[[], Node], spin: Callable[[Node], None] | None = None,
             own_signals: StopFlag | None = None, params_for: tuple[str, ...] = ()) -> int:
    """The Jazzy main pattern: init, build, spin, and always destroy and shut down.

    ``params_for``: the rig's nodes that read this node's ``--params-file`` files. Before ROS
    parses them, each must be a YAML mapping whose every section configures one of those
    nodes (ev_common.config.check_sections): ROS would ignore a section of another node, and
    rcl's parse errors reach Python as a traceback. A file ROS still refuses is a one-line
    error too (exit 2).

    ConfigError -> exit 2 with the message; NodeFault -> exit 3; Ctrl-C / SIGTERM (external
    shutdown) -> exit 0 after ``node.close()`` if it has one (a recorder closes its bag), or 4
    if ``node.unfinished()`` says why the run is not done (:class:`RunEnd`).
    With ``own_signals`` rclpy's signal handlers are off and the signals only set the flag,
    so the node's ``spin`` can finish its work (drain, close) with the context still alive.
    A node of a launched graph also stops when its launcher dies (:func:`die_with_launcher`).
    """
    die_with_launcher()
    if os.environ.get(realtime.REPORT_ENV):
        # a paced run's measures (ev_common.realtime): memory locked before rclpy allocates,
        # then one line of what this process got, which the launcher reads back
        refused = realtime.lock_memory_if_asked()
        if refused:
            print(f'warning: real-time: {refused}; memory stays pageable', file=sys.stderr)
        print(realtime.describe_self(), file=sys.stderr, flush=True)
    files = params_files_of(sys.argv)
    try:
        if files and params_for:
            check_sections(files, params_for, f'{"/".join(params_for)} parameters')
        _init(own_signals)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return EXIT_CONFIG
    except _rclpy.RCLError as exc:
        print(f'error: ROS could not start the node with the arguments '
              f'{" ".join(sys.argv[1:])}: {str(exc).splitlines()[0]}', file=sys.stderr)
        return EXIT_CONFIG
    node = None
    code = EXIT_OK
    try:
        node = make()
        if spin is None:
            WaitLoop(node).spin()
        else:
            spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        unfinished = getattr(node, 'unfinished', None)
        why = unfinished() if unfinished is not None else None
        if why:
            print(f'stopped before the run\'s end: {why}', file=sys.stderr)
            code = EXIT_STOPPED
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        code = EXIT_CONFIG
    except (NodeFault, ControllerFault) as exc:
        print(f'fault: {exc}', file=sys.stderr)
        code = EXIT_FAULT
    finally:
        # before the shutdown, which may take a while: the log's last line stays the fault's
        # time (a test reads the log's mtime as the moment the node stopped)
        print(NodeStats.line(), file=sys.stderr)
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                try:
                    close()
                except NodeFault as exc:
                    print(f'fault: {exc}', file=sys.stderr)
                    code = EXIT_FAULT
        # the status decided, before the teardown: tearing a Fast DDS participant down after a
        # peer was killed can crash the process (SIGSEGV, seen once in CI after the plant was
        # SIGKILLed; the class of rmw_fastrtps#761), and the launcher then reads the status
        # here instead of the signal (ev_rig.graph). The teardown itself stays: a publisher
        # that leaves without it takes its unacknowledged messages with it.
        print(f'{EXIT_STATUS_MARK}{code}', file=sys.stderr, flush=True)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        clean_up_after_launcher()
    return code


def stamp_ns(data: bytes) -> int:
    """Header stamp of a CDR message that starts with std_msgs/Header (or a Clock)."""
    sec = int.from_bytes(data[4:8], 'little', signed=True)
    nsec = int.from_bytes(data[8:12], 'little')
    return sec * 1_000_000_000 + nsec

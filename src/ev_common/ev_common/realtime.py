"""The real-time measures of a paced graph run, as a Linux real-time ROS 2 deployment takes them.

Three measures, each a launcher option (ev_rig.graph.launcher); ``--real-time`` turns on the
one that helps on the rig's 2-core host, the priority (benchmarks/realtime_benchmark.py, the
paper route: 6.7 % -> 0.01 % of the ticks more than 0.2 ms late), and leaves the two that
hurt there off unless asked for (the chain on one CPU has less headroom, the locked memory
adds page-population work):

- **priority**: the lockstep chain (the plant, the time master, and the two inverter
  controllers it waits for every tick, :data:`LOCKSTEP`) in the SCHED_FIFO class at
  ``priority`` (1-99), so that no normal process delays a tick once its inputs are there; the
  recorder, the driver and the differential one below it (the lowest FIFO priority, 1, for a
  chain at 1): the chain preempts them, but no normal process does, so the recorder, which
  nothing waits for, is not starved while the chain runs on a loaded machine (its readers'
  queues would overflow and the bag lose data). The chain blocks in
  its wait sets and the plant sleeps to each deadline (ev_common.pacing), so a FIFO process
  does not spin; the kernel's real-time throttling (sched_rt_runtime_us) is left as it is, so
  even a runaway one leaves the machine 5 % of each second.
- **affinity**: the chain on the last CPU the launcher may use, every other node on the rest:
  the chain runs one node at a time (the plant waits for the controllers, they for the plant),
  so one CPU serves it, and the recorder, a sixth of the graph's CPU per tick, no longer
  competes with it for a core. With one CPU there is nothing to separate (reported). With
  the priority too, the nodes run SCHED_RR at those priorities: processes that share a CPU
  at one priority take turns, where under FIFO a thread that busy-waits (Fast DDS's
  asynchronous writer, on a reader it starves) holds the CPU and the run stalls.
- **lock_memory**: each node locks its pages (mlockall(MCL_CURRENT | MCL_FUTURE)) as it
  starts, so that no page fault in the hot path waits for the disk.

Each measure is probed before the nodes start (:func:`probe`: a short child process tries it);
one the system refuses is reported with its reason and the run goes on paced without it. The
nodes of the chain say what they got as they start (:func:`describe_self`, one line in their
logs), which the launcher reads back (:func:`granted`).
"""
from __future__ import annotations

import ctypes
import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

#: The nodes, by log name (ev_rig.graph.launcher.NODE_LOGS), that step in lockstep every tick.
LOCKSTEP = ('plant', 'inverter_controller_left', 'inverter_controller_right')
#: In a node's environment: lock its memory as it starts (:func:`lock_memory_if_asked`).
LOCK_ENV = 'RIG_LOCK_MEMORY'
#: In a node's environment: log what scheduling it runs with (:func:`describe_self`).
REPORT_ENV = 'RIG_REAL_TIME_REPORT'
#: The line a node logs (:func:`describe_self`).
MARK = 'real-time measures: '
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclasses.dataclass(frozen=True)
class RealTimeMeasures:
    """What a paced run asks for: the lockstep chain's SCHED_FIFO priority (0: the normal
    class), the chain on a CPU of its own, every node's memory locked. The defaults are what
    ``--real-time`` asks for (module docstring)."""

    priority: int = 10
    affinity: bool = False
    lock_memory: bool = False

    def __post_init__(self) -> None:
        if not 0 <= self.priority <= 99:
            raise ValueError(f'real-time priority: 1-99 (SCHED_FIFO), or 0 for none; got '
                             f'{self.priority}')

    @classmethod
    def none(cls) -> 'RealTimeMeasures':
        return cls(priority=0, affinity=False, lock_memory=False)

    @classmethod
    def every(cls, priority: int = 10) -> 'RealTimeMeasures':
        return cls(priority=priority, affinity=True, lock_memory=True)

    def names(self) -> tuple[str, ...]:
        """The measures asked for, by name."""
        return tuple(n for n, on in (('priority', self.priority > 0),
                                     ('affinity', self.affinity),
                                     ('lock_memory', self.lock_memory)) if on)


_PROBE = {
    'priority': 'import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param({p}))',
    'lock_memory': ('import ctypes, os; libc = ctypes.CDLL(None, use_errno=True)\n'
                    'if libc.mlockall(3) != 0:\n'
                    '    raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))'),
}


def probe(measures: RealTimeMeasures, cpus: frozenset[int] | None = None) -> dict[str, str]:
    """Per measure asked for, why the system refuses it ('' where it grants it): each one tried
    in a child process (nothing of it stays). ``cpus``: the CPUs the launcher may use (default:
    its affinity)."""
    cpus = frozenset(os.sched_getaffinity(0)) if cpus is None else cpus
    out = {}
    for name in measures.names():
        if name == 'affinity':
            out[name] = '' if len(cpus) >= 2 else (
                f'one CPU ({min(cpus)}) is all this process may use: nothing to separate')
            continue
        code = _PROBE[name].format(p=measures.priority)
        res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                             timeout=30)
        err = res.stderr.strip().splitlines()
        out[name] = '' if res.returncode == 0 else (err[-1] if err else f'exit {res.returncode}')
    return out


def cpu_plan(cpus: frozenset[int]) -> tuple[frozenset[int], frozenset[int]]:
    """(the lockstep chain's CPUs, the other nodes'): the last CPU, and the rest."""
    last = max(cpus)
    return frozenset({last}), frozenset(cpus - {last})


def node_setup(node: str, measures: RealTimeMeasures, refused: dict[str, str],
               cpus: frozenset[int]):
    """The function a node's process runs before it executes its script (Popen's
    ``preexec_fn``; scheduling class and affinity are inherited by the script's Python and
    its threads), or None where nothing is to be set for ``node``."""
    chain = node in LOCKSTEP
    priority = 0
    if 'priority' in measures.names() and not refused.get('priority'):
        priority = measures.priority if chain else max(measures.priority - 1, 1)
    affinity = None
    if measures.affinity and not refused.get('affinity'):
        chain_cpus, others = cpu_plan(cpus)
        affinity = chain_cpus if chain else others
    if not priority and affinity is None:
        return None

    # with affinity the nodes share their CPUs (the chain's three processes one CPU), so they
    # take turns among equals (SCHED_RR): under FIFO a thread that busy-waits there (Fast
    # DDS's asynchronous writer, on a reader it starves) held the CPU and the run stalled
    policy = os.SCHED_RR if affinity is not None else os.SCHED_FIFO

    def setup() -> None:
        if affinity is not None:
            os.sched_setaffinity(0, affinity)
        if priority:
            os.sched_setscheduler(0, policy, os.sched_param(priority))
    return setup


def node_env(measures: RealTimeMeasures, refused: dict[str, str]) -> dict[str, str]:
    """The environment variables that ask every node to lock its memory and to log what it got
    (:func:`lock_memory_if_asked`, :func:`describe_self`)."""
    env = {REPORT_ENV: '1'}
    if measures.lock_memory and not refused.get('lock_memory'):
        env[LOCK_ENV] = '1'
    return env


def lock_memory_if_asked() -> str:
    """mlockall(MCL_CURRENT | MCL_FUTURE) where the launcher asked for it (:data:`LOCK_ENV`);
    '' when done or not asked, else why it failed (the node goes on with pageable memory)."""
    if os.environ.get(LOCK_ENV) != '1':
        return ''
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        errno = ctypes.get_errno()
        return f'mlockall refused: {os.strerror(errno)}'
    return ''


def locked_kb(pid: int | str = 'self') -> int:
    """The process's locked memory (VmLck, kB)."""
    text = Path(f'/proc/{pid}/status').read_text()
    m = re.search(r'^VmLck:\s+(\d+) kB', text, re.M)
    return int(m.group(1)) if m else 0


def describe_self() -> str:
    """This process's scheduling as :func:`granted` reads it back: the line a node logs."""
    policy = os.sched_getscheduler(0)
    name = {os.SCHED_FIFO: 'fifo', os.SCHED_RR: 'rr'}.get(policy, 'other')
    priority = os.sched_getparam(0).sched_priority
    cpus = ','.join(str(c) for c in sorted(os.sched_getaffinity(0)))
    return f'{MARK}policy={name} priority={priority} cpus={cpus} locked_kb={locked_kb()}'


_GRANTED = re.compile(re.escape(MARK) + r'policy=(\w+) priority=(\d+) cpus=([\d,]+) '
                      r'locked_kb=(\d+)')


def granted(log_text: str) -> dict | None:
    """What a node's log says it ran with (:func:`describe_self`): policy, priority, cpus,
    locked_kb; None where it did not say."""
    found = _GRANTED.findall(log_text)
    if not found:
        return None
    policy, priority, cpus, kb = found[-1]
    return {'policy': policy, 'priority': int(priority),
            'cpus': tuple(int(c) for c in cpus.split(',')), 'locked_kb': int(kb)}

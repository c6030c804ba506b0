"""Fast DDS's shared-memory files of a run, and their cleanup when a node could not.

Fast DDS's shared-memory transport keeps its segments, port queues and their locks as files in
/dev/shm (``fastrtps_*``, ``sem.fastrtps_*``). A process that exits normally removes its own; a
process killed by a signal it cannot handle (SIGKILL, the kernel's OOM killer) leaves them, and
they stay until the machine restarts (Fast DDS's own ``fastdds shm clean`` removes such
zombies, but the CLI is not on PyPI). The graph launcher takes a snapshot of these files before
it starts a run's nodes and, once every node has stopped, removes the ones the run created that
no process still has mapped or open (:func:`remove_stale`): a concurrent run's files are in use
and are left alone. A launcher killed by kill -9 cannot; then each node, as it exits, does the
same with the launcher's snapshot (:data:`BEFORE_ENV`), and the last one out finds every file
of the run unused. (Nodes that all exit at once, on the SIGTERM of the launcher's death, race
in Fast DDS's own cleanup of the port files they share: without this, some would stay.)
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

SHM = Path('/dev/shm')
#: The environment variable naming the launcher's snapshot file (one name per line).
BEFORE_ENV = 'RIG_SHM_BEFORE'
_PREFIXES = ('fastrtps_', 'sem.fastrtps_')


def fastdds_files(root: Path = SHM) -> set[str]:
    """Names of Fast DDS's files in ``root`` (empty where there is no /dev/shm)."""
    try:
        return {e.name for e in os.scandir(root) if e.name.startswith(_PREFIXES)}
    except OSError:
        return set()


def files_in_use(root: Path = SHM, pids: Iterable[int] | None = None) -> set[str]:
    """Names of the files in ``root`` that some process (of ``pids``; default: any) has mapped
    or open (/proc/*/maps and /proc/*/fd; the processes this user may inspect, i.e. every
    process of the rig's)."""
    used: set[str] = set()
    prefix = str(root) + '/'
    procs = (p for p in os.listdir('/proc') if p.isdigit()) if pids is None else map(str, pids)
    for pid in procs:
        try:
            with open(f'/proc/{pid}/maps') as f:
                for line in f:
                    at = line.find(prefix)
                    if at >= 0:
                        used.add(line[at + len(prefix):].split()[0])
            for fd in os.listdir(f'/proc/{pid}/fd'):
                target = os.readlink(f'/proc/{pid}/fd/{fd}')
                if target.startswith(prefix):
                    used.add(target[len(prefix):].split()[0])
        except OSError:
            continue        # the process ended meanwhile, or is not ours to inspect
    return used


def stale_since(before: set[str], root: Path = SHM) -> set[str]:
    """Fast DDS files created since ``before`` (a :func:`fastdds_files` snapshot) that no
    process uses any more."""
    new = fastdds_files(root) - before
    return new - files_in_use(root) if new else set()


def remove_stale(before: set[str], root: Path = SHM) -> list[str]:
    """Remove :func:`stale_since` ``before``; returns the names removed."""
    removed = []
    for name in sorted(stale_since(before, root)):
        try:
            (root / name).unlink()
            removed.append(name)
        except FileNotFoundError:
            pass
    return removed

"""Pacing of a simulation against the wall clock (the graph's ``--real-time`` mode).

Tick k's output is due at wall time t_0 + k Tc, t_0 the moment the first tick's inputs were in
(:meth:`Pacer.anchor`; :meth:`Pacer.start` before): the plant waits until then before it
publishes, so simulated time follows real time. A tick
whose output is ready later than its due time by more than ``tolerance_s`` is an *overrun*
(the next tick starts late); the pacer counts them and keeps the worst lateness. The clock
and the sleep are injected, so tests drive it with a fake clock.

Each tick's *lateness* is the time from its due time to the moment its output may go out:
after the sleep for an early tick (the sleep's own wake-up latency, what cyclictest measures),
at once for a late one. :meth:`Pacer.figures` gives its distribution as cyclictest reports
one: p50, p99, p99.9 and the maximum, with a histogram.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

#: The lateness histogram's bins (ms): 10 us wide up to 1 ms, then 0.1 ms up to 10 ms, then
#: one bin for everything later.
HISTOGRAM_EDGES_MS = tuple(np.round(np.concatenate(
    [np.arange(0.0, 1.0, 0.01), np.arange(1.0, 10.0, 0.1), [10.0, np.inf]]), 6).tolist())


class Pacer:
    """Waits for each tick's due time; counts the ticks that were late."""

    def __init__(self, tc_s: float, tolerance_s: float,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not tc_s > 0.0:
            raise ValueError(f'Pacer: tc_s must be > 0, got {tc_s!r}')
        if not tolerance_s >= 0.0:
            raise ValueError(f'Pacer: tolerance_s must be >= 0, got {tolerance_s!r}')
        self.tc_s = tc_s
        self.tolerance_s = tolerance_s
        self._clock = clock
        self._sleep = sleep
        self._t0: float | None = None
        self.ticks = 0
        self.overruns = 0
        self.worst_late_s = 0.0
        #: each tick's lateness (s), grown by doubling (no allocation per tick)
        self._late = np.zeros(1024)

    def start(self) -> None:
        """t_0: now (the state t = 0 is going out)."""
        self._t0 = self._clock()

    def anchor(self) -> None:
        """t_0: now, once the first tick's inputs are in. The first round trip carries every
        node's first-message work (its first sample through DDS, its first compiled call),
        ~0.5 s on the rig's host, which no later tick repeats; a run paced from before it
        would start half a second behind and spend its first second catching up. From here
        on the deadlines are absolute: no tick re-anchors them."""
        if self.ticks:
            raise RuntimeError('Pacer.anchor after the first paced tick')
        self._t0 = self._clock()

    def wait(self, k: int) -> bool:
        """Wait for tick k's due time t_0 + k Tc; True if it was already late (an overrun)."""
        if self._t0 is None:
            raise RuntimeError('Pacer.wait before Pacer.start')
        due = self._t0 + k * self.tc_s
        late = self._clock() - due
        if self.ticks == self._late.size:
            self._late = np.concatenate([self._late, np.zeros(self._late.size)])
        if late < 0.0:
            self._sleep(-late)
            self._late[self.ticks] = max(0.0, self._clock() - due)
            self.ticks += 1
            return False
        self._late[self.ticks] = late
        self.ticks += 1
        self.worst_late_s = max(self.worst_late_s, late)
        if late > self.tolerance_s:
            self.overruns += 1
            return True
        return False

    def lateness_s(self) -> np.ndarray:
        """Each paced tick's lateness (s), in order (a copy)."""
        return self._late[:self.ticks].copy()

    def figures(self) -> dict:
        """The lateness distribution (ms) as cyclictest reports it: p50, p99, p99.9, max
        (linear interpolation between ticks; NaN before any tick), the ticks and overruns, and
        the histogram (counts per bin of :data:`HISTOGRAM_EDGES_MS`)."""
        late_ms = self.lateness_s() * 1e3
        pct = (np.percentile(late_ms, [50.0, 99.0, 99.9]) if late_ms.size
               else np.full(3, np.nan))
        counts, _ = np.histogram(late_ms, bins=np.array(HISTOGRAM_EDGES_MS))
        return {'ticks': int(self.ticks), 'overruns': int(self.overruns),
                'tolerance_ms': self.tolerance_s * 1e3,
                'p50_ms': float(pct[0]), 'p99_ms': float(pct[1]), 'p999_ms': float(pct[2]),
                'max_ms': float(late_ms.max()) if late_ms.size else float('nan'),
                'histogram_counts': counts.tolist()}

    def write_report(self, path: str | Path, **extra) -> None:
        """:meth:`figures` and ``extra`` as JSON (how the plant node hands them to the
        recorder)."""
        Path(path).write_text(json.dumps({**self.figures(), **extra}))

    def summary(self) -> str:
        f = self.figures()
        return (f'paced at real time: {self.overruns} of {self.ticks} ticks overran '
                f'(started more than {self.tolerance_s * 1e3:g} ms late; the worst by '
                f'{self.worst_late_s * 1e3:.3f} ms); lateness p50 {f["p50_ms"]:.3f} ms, '
                f'p99 {f["p99_ms"]:.3f} ms, p99.9 {f["p999_ms"]:.3f} ms, '
                f'max {f["max_ms"]:.3f} ms')

"""The real-time pacer (ev_common.pacing) on a fake clock: it sleeps exactly to each tick's due
time, counts the ticks that are late beyond the tolerance, and keeps the worst lateness."""
import pytest

from ev_common.pacing import Pacer


class FakeClock:
    def __init__(self):
        self.now = 100.0
        self.slept = []

    def __call__(self):
        return self.now

    def sleep(self, dt):
        self.slept.append(dt)
        self.now += dt


def test_sleeps_to_each_due_time_when_the_work_is_fast():
    """1 ms ticks whose work takes 0.3 ms: each wait sleeps the remaining 0.7 ms and the tick's
    output goes out exactly at t_0 + k Tc; no overrun."""
    clock = FakeClock()
    p = Pacer(1e-3, 2e-4, clock=clock, sleep=clock.sleep)
    p.start()
    t0 = clock.now
    for k in range(1, 11):
        clock.now += 0.3e-3
        assert p.wait(k) is False
        assert clock.now == pytest.approx(t0 + k * 1e-3, abs=1e-12)
    assert p.overruns == 0 and p.ticks == 10
    assert clock.slept == pytest.approx([0.7e-3] * 10)


def test_counts_late_ticks_beyond_the_tolerance():
    """A tick whose work takes 1.5 ms is late by 0.5 ms (an overrun); the next catches up
    without sleeping while it is late; lateness within the tolerance is not an overrun."""
    clock = FakeClock()
    p = Pacer(1e-3, 2e-4, clock=clock, sleep=clock.sleep)
    p.start()
    t0 = clock.now
    clock.now += 1.5e-3
    assert p.wait(1) is True                     # 0.5 ms late
    clock.now += 0.6e-3                          # t0 + 2.1 ms: 0.1 ms late, tolerated
    assert p.wait(2) is False
    clock.now += 0.2e-3
    assert p.wait(3) is False                    # early again: sleeps to t0 + 3 ms
    assert clock.now == pytest.approx(t0 + 3e-3, abs=1e-12)
    assert p.overruns == 1 and p.worst_late_s == pytest.approx(0.5e-3)
    assert '1 of 3 ticks overran' in p.summary()


def test_the_deadlines_run_from_the_anchor_after_the_first_round_trip():
    """start() when the state t = 0 goes out, a first round trip of 0.5 s (every node's first
    message), anchor() when its inputs are in: tick 1 is due 1 ms after the anchor, not 0.5 s
    late; anchoring again once a tick was paced is refused (the deadlines stay absolute)."""
    clock = FakeClock()
    p = Pacer(1e-3, 2e-4, clock=clock, sleep=clock.sleep)
    p.start()
    clock.now += 0.5
    p.anchor()
    t0 = clock.now
    clock.now += 0.3e-3
    assert p.wait(1) is False
    assert clock.now == pytest.approx(t0 + 1e-3, abs=1e-12)
    assert p.overruns == 0 and p.lateness_s().max() < 1e-12
    with pytest.raises(RuntimeError, match='after the first paced tick'):
        p.anchor()


def test_bad_use_is_named():
    with pytest.raises(ValueError, match='tc_s'):
        Pacer(0.0, 1e-4)
    with pytest.raises(RuntimeError, match='before Pacer.start'):
        Pacer(1e-3, 1e-4).wait(1)


def test_the_lateness_figures_are_the_distributions_quantiles():
    """Tick k (k = 0..999) ready k + 0.5 us late: the p-quantile with linear interpolation is
    p (n - 1) + 0.5 us (p50: 500 us, p99: 989.51 us, p99.9: 998.501 us), the maximum 999.5 us;
    overruns are the ticks beyond a 201 us tolerance (799); the histogram holds every tick,
    ten per 10 us bin below 1 ms. (Every lateness is 0.5 us from a bin edge and from the
    tolerance, so the clock's rounding cannot move one.)"""
    clock = FakeClock()
    p = Pacer(1e-3, 201e-6, clock=clock, sleep=clock.sleep)
    p.start()
    t0 = clock.now
    for k in range(1000):
        clock.now = t0 + (k + 1) * 1e-3 + (k + 0.5) * 1e-6
        p.wait(k + 1)
    f = p.figures()
    # the fake clock's sums round at ~1e-13 s; the figures are in ms
    assert f['p50_ms'] == pytest.approx(0.5, abs=1e-9)
    assert f['p99_ms'] == pytest.approx(0.98951, abs=1e-9)
    assert f['p999_ms'] == pytest.approx(0.998501, abs=1e-9)
    assert f['max_ms'] == pytest.approx(0.9995, abs=1e-9)
    assert f['ticks'] == 1000 and f['overruns'] == 799
    assert sum(f['histogram_counts']) == 1000 and f['histogram_counts'][:100] == [10] * 100
    assert 'p99 0.990 ms' in p.summary()


def test_an_early_tick_is_as_late_as_its_wake_up():
    """A tick that sleeps to its due time is late by what the sleep overshoots: a sleep that
    wakes 30 us after the due time gives 30 us."""
    clock = FakeClock()

    def late_sleep(dt):
        clock.sleep(dt + 30e-6)
    p = Pacer(1e-3, 2e-4, clock=clock, sleep=late_sleep)
    p.start()
    clock.now += 0.5e-3
    p.wait(1)
    assert p.lateness_s() == pytest.approx([30e-6], abs=1e-12)
    assert p.overruns == 0

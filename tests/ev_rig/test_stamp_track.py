"""The recorder's completeness bookkeeping (ev_rig.graph.recorder_node.StampTrack): the same
verdicts as a check on the full list of stamps, in memory that does not grow with the run."""
import random
import tracemalloc

from ev_rig.graph.recorder_node import StampTrack

MS = 1_000_000


def reference(stamps, first, last):
    """The check on the full set of stamps: (is the run exactly first..last, how many of
    first..last arrived, the first missing one)."""
    got = set(stamps)
    want = range(first, last + 1, MS)
    missing = [t for t in want if t not in got]
    return (sorted(got) == list(want), len(want) - len(missing),
            missing[0] if missing else None)


def test_verdicts_equal_the_full_list_check():
    """Random records of 3..199 ticks with dropped, repeated and late stamps: every verdict of
    the tracker equals the full-list check's, exactly."""
    rng = random.Random(7)
    for _case in range(300):
        n = rng.randrange(3, 200)
        stamps = [k * MS for k in range(n)]
        for _ in range(rng.randrange(0, 6)):
            if stamps:
                del stamps[rng.randrange(len(stamps))]
        stamps += rng.sample(stamps, min(len(stamps), rng.randrange(0, 4)))   # repeats
        if len(stamps) > 3 and rng.random() < 0.5:                          # a late one
            k = rng.randrange(len(stamps) - 2)
            stamps.insert(k + 2, stamps.pop(k))
        track = StampTrack(MS)
        for t in stamps:
            track.add(t)
        for first, last in ((0, (n - 1) * MS), (MS, (n - 1) * MS), (0, (n + 1) * MS)):
            ok, within, missing = reference(stamps, first, last)
            assert track.is_run(first, last) == ok
            assert track.within(first, last) == within
            assert track.first_missing(first, last) == missing


def test_memory_does_not_grow_with_the_number_of_ticks():
    """A complete topic of 10^4 and of 10^6 ticks: the tracker's allocations after the run
    are the same (to 1 kB: a few ints), where a list of stamps would hold ~8 MB more."""
    sizes = []
    for n in (10_000, 1_000_000):
        tracemalloc.start()
        track = StampTrack(MS)
        base = tracemalloc.get_traced_memory()[0]
        for k in range(n):
            track.add(k * MS)
        sizes.append(tracemalloc.get_traced_memory()[0] - base)
        tracemalloc.stop()
        assert track.is_run(0, (n - 1) * MS) and track.count == n
    assert abs(sizes[1] - sizes[0]) < 1024, sizes


def test_gaps_beyond_the_bound_still_fail():
    """More gaps than MAX_GAPS: the topic is never reported complete."""
    track = StampTrack(MS)
    for k in range(0, 4 * StampTrack.MAX_GAPS, 2):
        track.add(k * MS)
    assert track.overflow and not track.is_run(0, (4 * StampTrack.MAX_GAPS - 2) * MS)

"""The real-time measures of a paced graph run (ev_common.realtime, ev_rig.graph.launcher): each
granted where the system permits it and read back from what the nodes say they run with, each
refusal reported with the run going on paced, the same messages as an unpaced run, and the
named errors. The paced runs last 0.3 s of simulated time: a SCHED_FIFO process of a test
never holds a CPU for more than that, and the kernel's real-time throttling stays as it is."""
import os
import subprocess
import sys

import numpy as np
import pytest

from ev_common import realtime
from ev_common.topics import PLANT_STATE_TOPIC
from ev_rig.analysis.metrics import load_run
from ev_rig.graph import launcher
from ev_rig.testing import recorded_messages

DURATION_S = 0.3


def _refusals() -> dict[str, str]:
    return {k: v for k, v in realtime.probe(realtime.RealTimeMeasures.every()).items() if v}


def test_the_cpu_plan_gives_the_lockstep_chain_the_last_cpu():
    assert realtime.cpu_plan(frozenset({0, 1})) == (frozenset({1}), frozenset({0}))
    assert realtime.cpu_plan(frozenset({2, 5, 7})) == (frozenset({7}), frozenset({2, 5}))
    refused = realtime.probe(realtime.RealTimeMeasures(priority=0, affinity=True),
                             cpus=frozenset({3}))
    assert 'one CPU (3)' in refused['affinity']


def test_a_process_reads_back_its_own_scheduling():
    """describe_self's line, parsed by granted, is what the OS says of this process."""
    got = realtime.granted('noise\n' + realtime.describe_self() + '\n')
    assert got['policy'] == {os.SCHED_OTHER: 'other', os.SCHED_FIFO: 'fifo',
                             os.SCHED_RR: 'rr'}.get(os.sched_getscheduler(0), 'other')
    assert set(got['cpus']) == os.sched_getaffinity(0)
    assert got['locked_kb'] == realtime.locked_kb()
    assert realtime.granted('no such line') is None


def test_real_time_asks_for_the_priority_alone_unless_told():
    """--real-time's measures: the SCHED_FIFO priority; affinity and locked memory on request
    (on the rig's 2-core host they make a paced run later, docs/graph.md)."""
    assert realtime.RealTimeMeasures().names() == ('priority',)
    assert realtime.RealTimeMeasures.every().names() == ('priority', 'affinity', 'lock_memory')
    assert realtime.RealTimeMeasures.none().names() == ()


def test_a_bad_priority_is_a_named_error_before_any_node_starts(tmp_path):
    with pytest.raises(ValueError, match='real-time priority: 1-99'):
        realtime.RealTimeMeasures(priority=120)
    out = subprocess.run([sys.executable, '-m', 'ev_rig.graph', '--duration', '0.1',
                          '--real-time', '--rt-priority', '120', '--out',
                          str(tmp_path / 'x.mcap')], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        'error: real-time priority: 1-99 (SCHED_FIFO), or 0 for none; got 120']
    assert not (tmp_path / 'x.logs').exists()      # refused before the run's folders


def test_a_paced_run_gets_every_measure_and_the_unpaced_runs_messages(tmp_path):
    """Every measure asked for, where the system grants them (root here): the plant and both
    inverter controllers run at priority 10 on the last CPU, the recorder, driver and
    differential at 9 on the others (SCHED_RR: with affinity the processes share CPUs), every
    node with its memory locked (VmLck > 0), as each logs as it starts; the bag's rig.pacing
    names the measures and the plant's scheduling; and the paced run's messages equal an
    unpaced run's, byte for byte (pacing moves only when they go out), but for /plant/state's
    count of late ticks."""
    refused = _refusals()
    if refused:
        pytest.skip(f'the system refuses real-time measures here: {refused}')
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip('one CPU: no affinity to give')
    codes = launcher.run_graph('paper_route', None, DURATION_S, tmp_path / 'rt.mcap',
                               tmp_path / 'rt', real_time=True,
                               measures=realtime.RealTimeMeasures.every())
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    got = launcher.real_time_report(tmp_path / 'rt')
    assert set(got) == set(launcher.NODE_LOGS)
    chain, others = realtime.cpu_plan(frozenset(os.sched_getaffinity(0)))
    for node, g in got.items():
        # round robin among the processes that share a CPU (ev_common.realtime: affinity)
        if node in realtime.LOCKSTEP:
            assert (g['policy'], g['priority'], set(g['cpus'])) == ('rr', 10, chain), node
        else:
            assert (g['policy'], g['priority'], set(g['cpus'])) == ('rr', 9, others), node
        assert g['locked_kb'] > 0, node
    pacing = load_run(tmp_path / 'rt.mcap').metadata['rig.pacing']
    assert pacing['measures'] == {'asked': ['priority', 'affinity', 'lock_memory'],
                                  'priority': 10, 'refused': {}}
    assert pacing['plant_scheduling']['policy'] == 'rr'
    codes = launcher.run_graph('paper_route', None, DURATION_S, tmp_path / 'free.mcap',
                               tmp_path / 'free')
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    assert launcher.real_time_report(tmp_path / 'free') == {}    # unpaced: no measures
    paced, paced_meta = recorded_messages(tmp_path / 'rt.mcap')
    free, free_meta = recorded_messages(tmp_path / 'free.mcap')
    assert paced.keys() == free.keys()
    for topic in free:
        if topic != PLANT_STATE_TOPIC:
            assert paced[topic] == free[topic], topic
    # /plant/state too, but for its count of the ticks that started late
    a, b = load_run(tmp_path / 'rt.mcap').state, load_run(tmp_path / 'free.mcap').state
    assert a.keys() == b.keys()
    for name in a:
        if name != 'pacing_overruns':
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # the metadata differ only in how the run was paced
    assert {k: v for k, v in paced_meta.items() if k != 'rig.pacing'} == \
        {k: v for k, v in free_meta.items() if k != 'rig.pacing'}


def test_a_refused_measure_is_named_and_the_run_goes_on_paced(tmp_path, monkeypatch, capsys):
    """A system that refuses every measure (the probe's answer replaced): one line per measure
    with its reason, the nodes in the normal class, free on every CPU, memory pageable, the
    run paced to its end and the refusals in rig.pacing."""
    why = {'priority': 'PermissionError: [Errno 1] Operation not permitted',
           'affinity': 'one CPU (0) is all this process may use: nothing to separate',
           'lock_memory': 'OSError: [Errno 12] Cannot allocate memory'}
    monkeypatch.setattr(realtime, 'probe', lambda measures, cpus=None: dict(why))
    codes = launcher.run_graph('paper_route', None, DURATION_S, tmp_path / 'rt.mcap',
                               tmp_path / 'rt', real_time=True,
                               measures=realtime.RealTimeMeasures.every())
    assert codes['plant'] == 0 and codes['recorder'] == 0, codes
    err = capsys.readouterr().err
    for name, reason in why.items():
        assert (f'graph: real-time measure {name} refused: {reason}; the run goes on paced '
                'without it') in err
    for node, g in launcher.real_time_report(tmp_path / 'rt').items():
        assert (g['policy'], set(g['cpus'])) == ('other', os.sched_getaffinity(0)), node
        assert g['locked_kb'] == 0, node
    pacing = load_run(tmp_path / 'rt.mcap').metadata['rig.pacing']
    assert pacing['real_time'] is True and pacing['measures']['refused'] == why

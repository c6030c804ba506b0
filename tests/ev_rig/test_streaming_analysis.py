"""The analysis folded over a run's segments (ev_rig.analysis.metrics.analyze_stream, the
command line's, in memory bounded whatever the run's length) against the whole-run
analysis, one array pass per metric over the whole bag read at once
(tests/ev_rig/whole_run_reference.py), on the paper route and every shipped scenario.

Tolerance: a figure that is a sum (an RMS, a mean, an energy of the copper-loss split) is
summed per segment and then over the segments, where the reference sums it in one pairwise
pass: the two orders round differently, by a few units in the last place of the sum (observed
below 1e-15 relative); 1e-12 relative bounds that for the runs' ~1e6 terms. Every other
figure (step times, crossings, extremes, counts, intervals, the energy rows) is the same
float."""
import dataclasses
import math

import numpy as np
import pytest

from ev_common.bag import BagError
from ev_rig.analysis.load import iter_run, load_run
from ev_rig.analysis.metrics import analyze, analyze_stream, detail_data
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import load_scenario, resolve
from ev_rig.testing import shipped_scenarios
from tests.ev_rig import whole_run_reference as reference

SUM_RTOL = 1e-12
#: The shipped scenarios are 10-20 s, but one: a WLTC class 3b run of 30 min, whose first
#: 130 s (the first phase's first stop and restart, two recorded sample windows) stand for it.
LONGEST_S = 130.0


def _differences(a, b, path=''):
    """(path, a, b) of every leaf where two metrics' dicts differ beyond SUM_RTOL."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        return [x for k in a for x in _differences(a[k], b[k], f'{path}.{k}')]
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return [(path, len(a), len(b))]
        return [x for i, (p, q) in enumerate(zip(a, b)) for x in _differences(p, q,
                                                                            f'{path}[{i}]')]
    if isinstance(a, float) and isinstance(b, float):
        if (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=SUM_RTOL,
                                                             abs_tol=0.0):
            return []
    elif a == b:
        return []
    return [(path, a, b)]


def _assert_same(metrics, ref):
    diffs = _differences(dataclasses.asdict(ref), dataclasses.asdict(metrics))
    assert not diffs, diffs[:10]


def _check(bag, segments_s):
    ref_metrics, ref_data = reference.analyze(bag)
    metrics, data = analyze(bag)
    _assert_same(metrics, ref_metrics)
    assert data.detail_window_s == pytest.approx(reference.zoom_window(ref_metrics, ref_data),
                                                 rel=1e-12)
    for f in ('t_cmd', 'wheel_ref', 't_plant', 'wheel_speed', 'torque_ref', 'flux_ref',
              'brake_torque', 'samples', 'sample_tick'):
        assert np.array_equal(getattr(data, f), getattr(ref_data, f), equal_nan=True), f
    assert data.state.keys() == ref_data.state.keys()
    for k, v in ref_data.state.items():
        assert np.array_equal(data.state[k], v, equal_nan=True), k
    for segment_s, hold_s in segments_s:
        streamed, overview = analyze_stream(bag, segment_s=segment_s, hold_s=hold_s)
        _assert_same(streamed, ref_metrics)
        assert overview.detail_window_s == pytest.approx(data.detail_window_s, rel=1e-12)
    return metrics, data


@pytest.mark.parametrize('mechanics', ['motor_only', 'vehicle'])
def test_the_paper_route_streams_as_the_whole_run(request, mechanics):
    """Segments of 0.37 s cut every window, run and excursion somewhere; 0.5 s segments
    start exactly at the route's steps (whole seconds and halves): a step at a segment's
    first tick; with a hold of one vehicle period, the least a composed runner's bag needs
    (it writes a period's samples after the period's state, maybe in the next chunk)."""
    _result, _m, _d = request.getfixturevalue(f'paper_{mechanics}')
    metrics, data = _check(_result.bag_path, ((0.37, 2.0), (0.5, 2.0), (0.5, 0.01)))
    assert any(mm.steps for mm in metrics.motors)
    # the step at a segment's start: 0.5 s segments begin at every step's tick
    steps = {s.t_step_s for mm in metrics.motors for s in mm.steps}
    assert any(abs(t / 0.5 - round(t / 0.5)) < 1e-9 for t in steps)


@pytest.mark.parametrize('scenario', shipped_scenarios())
def test_every_shipped_scenario_streams_as_the_whole_run(tmp_path, scenario):
    s = load_scenario(scenario)
    r = resolve(s)
    if r.duration_s > LONGEST_S:
        s = s.replace(duration_s=LONGEST_S, recording='windows')
    bag = run(resolve(s), tmp_path / f'{scenario}.mcap', progress=False).bag_path
    metrics, data = _check(bag, ((0.37, 2.0), (7.0, 2.0)))
    assert metrics.duration_s == pytest.approx(min(r.duration_s, LONGEST_S))


def test_segments_tile_the_run_and_share_their_boundary_rows(paper_motor_only):
    """Consecutive segments: ticks end to end, a segment's last plant row is the next one's
    first, its samples are its own ticks' (and, joined, the whole run in memory)."""
    bag = paper_motor_only[0].bag_path
    whole = load_run(bag)
    tick = 0
    previous = None
    for seg in iter_run(bag, segment_s=1.3):
        m = len(seg.t_cmd)
        assert seg.tick0 == tick
        assert np.array_equal(seg.t_cmd, whole.t_cmd[tick:tick + m])
        assert np.array_equal(seg.t_plant[:m + 1], whole.t_plant[tick:tick + m + 1])
        if previous is not None:
            assert previous.t_plant[-1] == seg.t_plant[0]
        assert np.all((seg.sample_tick >= 0) & (seg.sample_tick < m))
        tick += m
        previous = seg
    assert tick == len(whole.t_cmd)


def test_the_detail_window_is_read_at_full_resolution(paper_motor_only):
    bag = paper_motor_only[0].bag_path
    metrics, overview = analyze_stream(bag, segment_s=2.0)
    t0, t1 = overview.detail_window_s
    detail = detail_data(bag, (t0, t1))
    t_s = detail.sample('t_s')
    # every switching period of the window and the 0.1 s before it (Ts 50 us)
    ts = float(overview.metadata['rig.plant']['sim']['ts_s'])
    inside = t_s[(t_s >= t0 - 0.1) & (t_s < t1)]
    assert inside.size == pytest.approx((t1 - t0 + 0.1) / ts, abs=2)
    assert np.all(np.abs(np.diff(inside) - ts) < 1e-9)
    # the overview keeps every k-th tick, at most 2 x OVERVIEW_POINTS
    from ev_rig.analysis.metrics import OVERVIEW_POINTS
    assert len(overview.t_cmd) <= 2 * OVERVIEW_POINTS
    assert metrics.duration_s == pytest.approx(20.0)


def test_bad_segmentation_is_refused_by_name(paper_motor_only):
    bag = paper_motor_only[0].bag_path
    with pytest.raises(ValueError, match='segment_s must be > 0'):
        next(iter_run(bag, segment_s=0.0))
    with pytest.raises(BagError, match='bag not found'):
        analyze_stream(bag.with_name('missing.mcap'))

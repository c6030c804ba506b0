"""The analysis's assembly of /plant/state rows (ev_rig.analysis.load._state_rows) against a
direct reference: concatenate every message's rows with NaN where a channel is missing, then
sort by time (stable). The groups come as the chunk reader gives them: a block of one length
per chunk, a lone message (the one-row state at t_0) after it, messages of another column set
(another law's state), chunks out of time order, and a group whose rows fall between the
other chunks' rows."""
import numpy as np

from ev_rig.analysis.load import _state_rows


def _reference(groups, keep):
    names = [k for k in keep if any(k in label for label, _rows in groups)]
    blocks = []
    for label, rows in groups:
        full = np.full((rows.shape[0], len(names)), np.nan)
        for j, name in enumerate(names):
            if name in label:
                full[:, j] = rows[:, label.index(name)]
        blocks.append(full)
    rows = np.concatenate(blocks)
    return names, rows[np.argsort(rows[:, 0], kind='stable')]


def test_state_rows_equal_the_sorted_concatenation():
    rng = np.random.default_rng(7)
    keep = ('t_s', 'soc', 'v_dc_v', 'left_master', 'right_master', 'absent')
    label_a = ['t_s', 'soc', 'v_dc_v', 'left_master', 'right_master', 'other']
    label_b = ['t_s', 'v_dc_v', 'soc', 'left_vector']       # another law: no master column
    groups, t = [], 0.0
    for chunk in range(12):
        n = int(rng.integers(1, 40))
        times = t + 0.01 * np.arange(1, n + 1)
        label = label_a if chunk % 4 else label_b
        rows = rng.normal(size=(n, len(label)))
        rows[:, 0] = times
        groups.append((label, rows))
        if chunk == 0:      # the t_0 row after its chunk's block
            lone = rng.normal(size=(1, len(label_a)))
            lone[0, 0] = 0.0
            groups.append((label_a, lone))
        t = times[-1]
    groups[5], groups[6] = groups[6], groups[5]     # a chunk out of order
    spread = rng.normal(size=(9, len(label_a)))     # rows that fall between other chunks'
    spread[:, 0] = np.sort(rng.uniform(0.0, t, size=9))
    groups.append((label_a, spread))
    groups[3][1][2, 0] = groups[3][1][1, 0]          # equal times keep their order
    expected_names, expected = _reference(groups, keep)
    parts = [(None, [g]) for g in groups[:4]] + [(None, groups[4:])]
    names, rows = _state_rows(parts, keep, 'test.mcap')
    assert names == expected_names == ['t_s', 'soc', 'v_dc_v', 'left_master', 'right_master']
    assert parts == []          # consumed: each chunk's rows released once placed
    np.testing.assert_array_equal(rows, expected)     # the same numbers, NaN where missing
    assert np.isnan(rows[:, 3]).sum() == sum(r.shape[0] for lab, r in groups if lab is label_b)

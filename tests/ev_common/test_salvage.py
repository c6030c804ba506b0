"""Salvage of damaged bags (ev_common.salvage): a bag cut short or left .partial gives back its
complete records, says how many and up to when, and analyses; other files are refused by
name."""
import subprocess
import sys

import pytest

from ev_common.bag import BagError, read_bag, recording_problems
from ev_common.salvage import salvage


@pytest.fixture(scope='module')
def whole_bag(tmp_path_factory):
    from ev_rig.compose.runner import run
    from ev_rig.compose.scenario import Scenario, resolve
    d = tmp_path_factory.mktemp('salvage')
    # 2 s: several 4 MB chunks, so that a cut keeps complete ones
    return run(resolve(Scenario(duration_s=2.0)), d / 'whole.mcap', progress=False).bag_path


@pytest.mark.parametrize('name', ['cut.mcap', 'cut.mcap.partial'])
def test_a_cut_bag_gives_back_a_prefix_of_every_topic(whole_bag, tmp_path, name):
    """The bag cut at 60 % of its bytes (no summary, a chunk cut in two): the salvaged bag holds,
    topic by topic, the first messages of the whole bag exactly, up to the stamp the report
    gives, and says it is incomplete; the analysis takes it."""
    data = whole_bag.read_bytes()
    cut = tmp_path / name
    cut.write_bytes(data[:int(0.6 * len(data))])
    with pytest.raises(BagError):
        read_bag(cut)                   # the indexed reader cannot open it
    report = salvage(cut)
    assert report.damage and 0 < report.messages
    assert report.output.endswith('cut.salvaged.mcap')
    whole = read_bag(whole_bag)
    got = read_bag(report.output)
    assert recording_problems(got.metadata) == [report.summary()]
    assert got.metadata['rig.scenario'] == whole.metadata['rig.scenario']
    total = 0
    for topic, msgs in got.messages.items():
        assert msgs == whole.messages[topic][:len(msgs)], topic
        if msgs:
            assert report.topics[topic] == (len(msgs), msgs[-1][0] * 1e-9)
        total += len(msgs)
    assert total == report.messages
    assert 0 < report.last_time_s < 2.0
    from ev_rig.analysis.metrics import analyze
    m, _d = analyze(report.output, accept_incomplete=True)
    assert 0 < m.duration_s <= report.last_time_s + 1e-9


def test_the_command_line_salvages_and_analyses(whole_bag, tmp_path):
    cut = tmp_path / 'run.mcap.partial'
    data = whole_bag.read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    p = subprocess.run([sys.executable, '-m', 'ev_rig.analyze', '--salvage', '--no-plots',
                        str(cut)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert 'salvaged' in p.stdout and 'the rest is lost' in p.stdout
    assert 'analysing an incomplete recording' in p.stderr


def test_files_that_are_not_rig_bags_are_named(tmp_path):
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    with pytest.raises(BagError, match='empty'):
        salvage(empty)
    text = tmp_path / 'notes.mcap'
    text.write_text('not a bag\n')
    with pytest.raises(BagError, match='not an MCAP file'):
        salvage(text)
    from mcap.writer import Writer
    other = tmp_path / 'other.mcap'
    with other.open('wb') as f:
        w = Writer(f)
        w.start(profile='x-custom', library='someone else 1.0')
        w.finish()
    with pytest.raises(BagError, match="someone else 1.0"):
        salvage(other)

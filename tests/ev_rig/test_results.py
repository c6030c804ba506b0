"""The published results (docs/results, ev_rig.results): every table there is the one its
command drew from its measurements."""
import json

import pytest

from ev_rig import results


def test_every_published_table_is_what_its_figures_draw():
    """Each block of docs/results/*.md, drawn again from the figures its command stored beside
    it, is the page's text word for word; no block lacks figures, no figures lack a block."""
    assert results.RESULTS_DIR.is_dir()
    assert list(results.RESULTS_DIR.glob('*.json')), 'no published results'
    assert results.problems() == []
    for store in results.RESULTS_DIR.glob('*.json'):
        for name, entry in json.loads(store.read_text()).items():
            assert entry['command'].startswith(('python -m ev_rig.', 'python benchmarks/')), name
            assert entry['kind'] in results.KINDS and entry['machine'] and entry['date'], name


def test_publishing_writes_the_block_keeps_the_prose_and_catches_an_edit(tmp_path):
    """A first block starts the page; a second is added after it; publishing one again
    replaces it and leaves the docs' own text alone; a figure changed by hand in the page is
    found; a bad name is refused."""
    figures = {'axes': ['x'], 'columns': ['x', 'status', 'energy_drawn_j'],
               'rows': [{'x': 1.0, 'status': 'ok', 'energy_drawn_j': 12.5, 'error': None}]}
    page = results.publish('study', 'sweep', figures, 'python -m ev_rig.sweep s.yaml',
                           tmp_path, title='A study')
    assert page.read_text().startswith('# A study\n')
    page.write_text(page.read_text() + '\nWhat the numbers say.\n')
    results.publish('study/more', 'sweep', figures, 'python -m ev_rig.sweep t.yaml', tmp_path)
    figures['rows'][0]['energy_drawn_j'] = 13.5
    results.publish('study', 'sweep', figures, 'python -m ev_rig.sweep s.yaml', tmp_path)
    text = page.read_text()
    assert '| 1 | ok | 13.5 |' in text and '| 1 | ok | 12.5 |' in text   # study, study/more
    assert 'What the numbers say.' in text and set(results.blocks_of(text)) == {'study',
                                                                               'study/more'}
    assert results.problems(tmp_path) == []
    page.write_text(text.replace('| 1 | ok | 13.5 |', '| 1 | ok | 11.5 |'))
    assert results.problems(tmp_path) == [
        'study.md: block study is not what its figures draw: publish it again '
        '(python -m ev_rig.sweep s.yaml --publish study)']
    # redrawing draws the blocks from their figures again, the page's own text untouched
    assert results.redraw(tmp_path) == ['study']
    assert results.problems(tmp_path) == [] and 'What the numbers say.' in page.read_text()
    assert '| 1 | ok | 13.5 |' in page.read_text() and results.redraw(tmp_path) == []
    with pytest.raises(ValueError, match='--publish takes DOC or DOC/BLOCK'):
        results.check_name('Docs/x y')

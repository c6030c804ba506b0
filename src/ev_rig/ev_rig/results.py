"""The published results: the tables of docs/results/, each written by the command that
measures it.

A study run with ``--publish NAME`` (``python -m ev_rig.compare``, ``ev_rig.wltp``,
``ev_rig.vmsc``, ``ev_rig.sweep``) writes, besides its own files in ``--out``:

- ``docs/results/<doc>.json`` entries: for each published block the command line, the
  machine, the date, the rig's version, the kind of table and the figures it is drawn from;
- ``docs/results/<doc>.md``: that table, between the markers ``<!-- results NAME -->`` and
  ``<!-- end results NAME -->``, headed by the command and the machine. Text outside the
  markers is the docs' own (what the numbers say) and is kept as it is.

``NAME`` is ``<doc>`` or ``<doc>/<block>`` (several tables in one page: ``wltp/losses``).
tests/ev_rig/test_results.py draws every block again from its figures and checks that the
page holds exactly that, so a table in the docs is always the one its command wrote from its
measurements (a figure typed in by hand, or left behind by a table's change, fails the test).
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import re
import shlex
import sys
from pathlib import Path
from typing import Callable

#: Where the published pages live (the repository's docs/results/).
RESULTS_DIR = Path(__file__).resolve().parents[3] / 'docs' / 'results'
#: The kinds of table a block can hold: what draws it from its figures.
KINDS = ('run', 'compare', 'wltp', 'vmsc', 'sweep', 'table')
_NAME = re.compile(r'[a-z0-9_]+(/[a-z0-9_]+)?')


def renderer(kind: str) -> Callable[[object], str]:
    """The function that draws a block of ``kind`` from its figures (the study's own)."""
    if kind not in KINDS:
        raise ValueError(f'no kind of published table {kind!r}; kinds: {", ".join(KINDS)}')
    if kind == 'run':
        from ev_rig.analysis.metrics import render
    elif kind == 'sweep':
        from ev_rig.studies.sweep import render
    elif kind == 'table':
        render = render_table
    else:
        from ev_rig.studies.reports import REPORTS
        render = REPORTS[kind].render
    return render


def render_table(figures: dict) -> str:
    """A benchmark's table (kind ``table``): ``{'caption', 'columns', 'rows'}``, the cells as
    the benchmark formatted them."""
    lines = [figures['caption'], '', '| ' + ' | '.join(figures['columns']) + ' |',
             '|' + '---|' * len(figures['columns'])]
    lines += ['| ' + ' | '.join(str(c) for c in row) + ' |' for row in figures['rows']]
    return '\n'.join(lines)


def check_name(name: str) -> str:
    """``--publish``'s value, checked: ``doc`` or ``doc/block``, lower case."""
    if not _NAME.fullmatch(name):
        raise ValueError(f'--publish takes DOC or DOC/BLOCK (lower-case letters, digits, _), '
                         f'got {name!r}')
    return name


def machine() -> str:
    """The machine a figure was measured on: CPU model and logical cores (Linux), else the
    platform's processor string."""
    model = ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{model or platform.processor() or platform.machine()}, {os.cpu_count()} cores'


def command_line(prog: str, argv: list[str] | None) -> str:
    """The command as a user would type it again."""
    args = sys.argv[1:] if argv is None else argv
    return ' '.join([prog, *(shlex.quote(a) for a in args)])


def block_text(entry: dict) -> str:
    """A block's contents, drawn from its entry (header, then the table)."""
    table = renderer(entry['kind'])(entry['data'])
    return (f'Written by `{entry["command"]}` on {entry["machine"]}, {entry["date"]} '
            f'(rig {entry["version"]}).\n\n{table}\n')


def markers(name: str) -> tuple[str, str]:
    return (f'<!-- results {name}: written by its command (ev_rig.results); do not edit -->',
            f'<!-- end results {name} -->')


def blocks_of(text: str) -> dict[str, str]:
    """The blocks of a page by name, their contents between the markers."""
    found = re.findall(r'<!-- results ([a-z0-9_/]+): [^\n]*-->\n(.*?)<!-- end results \1 -->',
                       text, flags=re.S)
    return dict(found)


def _with_block(text: str, name: str, body: str) -> str:
    """``text`` with block ``name``'s contents (between its markers) replaced by ``body``."""
    begin, end = markers(name)
    return re.sub(re.escape(begin) + r'\n.*?' + re.escape(end),
                  lambda _m: f'{begin}\n{body}{end}', text, count=1, flags=re.S)


def publish(name: str, kind: str, data, command: str, results_dir: Path = RESULTS_DIR,
            title: str | None = None) -> Path:
    """Write block ``name`` of kind ``kind`` with the figures ``data`` (JSON) into its page
    and the page's figures file; returns the page. A new page starts with ``title``."""
    check_name(name)
    doc = name.split('/')[0]
    page, store = results_dir / f'{doc}.md', results_dir / f'{doc}.json'
    results_dir.mkdir(parents=True, exist_ok=True)
    entries = json.loads(store.read_text()) if store.exists() else {}
    from ev_rig import __version__
    entry = {'command': command, 'machine': machine(),
             'date': datetime.date.today().isoformat(), 'version': __version__, 'kind': kind,
             'data': json.loads(json.dumps(data, default=float))}
    entries[name] = entry
    text = page.read_text() if page.exists() else f'# {title or doc}\n'
    if name in blocks_of(text):
        text = _with_block(text, name, block_text(entry))
    else:
        begin, end = markers(name)
        text = text.rstrip('\n') + f'\n\n{begin}\n{block_text(entry)}{end}\n'
    # keys in their order: a table may lay its columns out by a mapping's order
    store.write_text(json.dumps(entries, indent=1) + '\n')
    page.write_text(text)
    return page


def problems(results_dir: Path = RESULTS_DIR) -> list[str]:
    """What does not hold in the published pages: a block whose text is not the one its
    figures draw (edited by hand, or drawn by a table of another shape since), a block without
    figures, figures without a block."""
    out = []
    for store in sorted(results_dir.glob('*.json')):
        page = store.with_suffix('.md')
        entries = json.loads(store.read_text())
        blocks = blocks_of(page.read_text()) if page.exists() else {}
        for name, entry in entries.items():
            if name not in blocks:
                out.append(f'{page.name}: no block {name} (its figures are in {store.name})')
            elif blocks[name] != block_text(entry):
                again = entry['command'] if '--publish' in entry['command'] else \
                    f'{entry["command"]} --publish {name}'
                out.append(f'{page.name}: block {name} is not what its figures draw: '
                           f'publish it again ({again})')
        out += [f'{page.name}: block {name} has no figures in {store.name}'
                for name in blocks if name not in entries]
    for page in sorted(results_dir.glob('*.md')):
        if not page.with_suffix('.json').exists() and blocks_of(page.read_text()):
            out.append(f'{page.name}: blocks without a figures file')
    return out


def redraw(results_dir: Path = RESULTS_DIR) -> list[str]:
    """Draw every block again from its stored figures (its command, machine and date stay):
    for a table whose layout or caption changed, not its figures. Returns the blocks whose
    text changed."""
    changed = []
    for store in sorted(results_dir.glob('*.json')):
        page = store.with_suffix('.md')
        if not page.exists():
            continue
        text = page.read_text()
        blocks = blocks_of(text)
        for name, entry in json.loads(store.read_text()).items():
            body = block_text(entry)
            if name in blocks and blocks[name] != body:
                text = _with_block(text, name, body)
                changed.append(name)
        page.write_text(text)
    return changed


if __name__ == '__main__':
    # python -m ev_rig.results: check the published pages; --redraw: draw them again from
    # their figures first
    if sys.argv[1:] == ['--redraw']:
        print('redrawn: ' + (', '.join(redraw()) or 'none'))
    found = problems()
    print('\n'.join(found) or f'{RESULTS_DIR}: every block is what its figures draw')
    sys.exit(1 if found else 0)

"""The docs name the tests that show what they state (docs/faults.md's table, and others):
each named test file exists, and each named test is defined in it, so a renamed or removed
test cannot leave a reference behind."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = re.compile(r'(tests/[A-Za-z0-9_/]+\.py)(?:::([A-Za-z0-9_]+))?')


def test_every_test_the_docs_name_exists():
    pages = [ROOT / 'README.md', *sorted((ROOT / 'docs').rglob('*.md'))]
    refs = {(page.relative_to(ROOT), m.group(1), m.group(2))
            for page in pages for m in REFERENCE.finditer(page.read_text())}
    assert len(refs) > 20            # the fault table alone names more
    missing = []
    for page, file, name in sorted(refs, key=str):
        path = ROOT / file
        if not path.is_file():
            missing.append(f'{page}: {file}')
        elif name and not re.search(rf'^def {name}\(', path.read_text(), re.MULTILINE):
            missing.append(f'{page}: {file}::{name}')
    assert not missing, missing

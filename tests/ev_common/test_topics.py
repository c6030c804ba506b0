"""The topic contract is one table in the docs and one module in the code: they agree."""
from pathlib import Path

from ev_common.topics import TOPICS, markdown_table


def test_docs_table_is_the_module_table():
    doc = (Path(__file__).resolve().parents[2] / 'docs' / 'topics.md').read_text()
    assert markdown_table() in doc, 'regenerate with: python -m ev_common.topics'


def test_topic_names_are_unique_and_typed():
    names = [t.name for t in TOPICS]
    assert len(names) == len(set(names))
    assert all(t.type.count('/msg/') == 1 for t in TOPICS)

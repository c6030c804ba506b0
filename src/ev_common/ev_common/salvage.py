"""Salvage of a damaged rig bag: a file cut short (a crash mid-write, a copy interrupted) or one
still named ``.partial``.

Such a file has no summary, so the indexed reader cannot open it. :func:`salvage` reads it as a
stream from the start (mcap's StreamReader, CRCs checked), keeps every complete record up to
the first damaged one (a truncated record, a chunk whose CRC or compression is broken) and
writes them into a new bag through the rig's writer, with the original metadata and a
``rig.recording`` that says it is incomplete and what was recovered. The analysis then takes
it with ``accept_incomplete``. Files that are empty, not MCAP, or MCAP from another program
are refused with a named error.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ev_common import rosbag2
from ev_common.bag import LIBRARY, BagError, BagWriter, mark_recording
from ev_common.topics import TOPICS

MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclasses.dataclass(frozen=True)
class SalvageReport:
    """What :func:`salvage` recovered."""

    source: str
    output: str
    messages: int
    #: per topic: (messages, last stamp in s)
    topics: dict[str, tuple[int, float]]
    #: the last stamp recovered (s), over all topics
    last_time_s: float
    #: why the reading stopped: the damage found, or '' when the file ended cleanly
    damage: str

    def summary(self) -> str:
        head = (f'salvaged {self.messages} messages up to t = {self.last_time_s:.6f} s from '
                f'{self.source} into {self.output}')
        return head + (f'; the rest is lost ({self.damage})' if self.damage else '')


def salvage(path: str | Path, out: str | Path | None = None) -> SalvageReport:
    """Recover the complete records of the rig bag ``path`` into ``out`` (default: beside it,
    ``<stem>.salvaged.mcap``)."""
    from mcap.records import Channel, Header, Message, Metadata
    from mcap.stream_reader import StreamReader

    path = Path(path)
    if not path.is_file():
        raise BagError(f'{path}: no such file')
    size = path.stat().st_size
    if size == 0:
        raise BagError(f'{path}: the file is empty (nothing was recorded)')
    with path.open('rb') as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f'{path}: not an MCAP file (no MCAP magic at its start)')
    name = path.name.removesuffix('.partial')
    stem = name.removesuffix('.mcap')
    out = Path(out) if out is not None else path.with_name(f'{stem}.salvaged.mcap')
    channels: dict[int, str] = {}
    metadata: dict[str, dict[str, str]] = {}
    known = {t.name for t in TOPICS}
    counts: dict[str, int] = {}
    last_ns: dict[str, int] = {}
    damage = ''
    bag = None              # opened at the first message: the metadata records come before
    try:
        with path.open('rb') as f:
            reader = StreamReader(f, validate_crcs=True)
            try:
                for record in reader.records:
                    if isinstance(record, Header):
                        if record.profile != 'ros2' or not record.library.startswith('ev_rig'):
                            raise BagError(f'{path}: an MCAP file of {record.library!r} (profile '
                                           f'{record.profile!r}), not a bag of the rig '
                                           f'({LIBRARY!r}): nothing to salvage')
                    elif isinstance(record, Channel):
                        channels[record.id] = record.topic
                    elif isinstance(record, Metadata) and record.name != rosbag2.RECORD_NAME:
                        # (the salvaged bag gets its own rosbag2 record, of what it holds)
                        metadata[record.name] = dict(record.metadata)
                    elif isinstance(record, Message):
                        topic = channels.get(record.channel_id)
                        if topic not in known:
                            continue
                        if bag is None:
                            bag = BagWriter(out, TOPICS, metadata)
                        # written as it is read: memory stays flat whatever the bag's size
                        bag.write(topic, record.log_time, bytes(record.data))
                        counts[topic] = counts.get(topic, 0) + 1
                        last_ns[topic] = max(last_ns.get(topic, 0), record.log_time)
            except BagError:
                raise
            except Exception as exc:    # noqa: BLE001 - any damage ends the readable part
                damage = f'damaged at or after byte {f.tell()} of {size}: {type(exc).__name__}'
                damage += f' {exc}' if str(exc) else ''
        if bag is None:
            raise BagError(f'{path}: no complete message before the damage '
                           f'({damage or "no messages"})')
        report = SalvageReport(str(path), str(out), sum(counts.values()),
                               {t: (counts[t], last_ns[t] * 1e-9) for t in sorted(counts)},
                               max(last_ns.values()) * 1e-9, damage)
        mark_recording(bag, [report.summary()])
        bag.close()
        bag = None
    finally:
        if bag is not None:         # refused or failed half-way: no salvaged file is left
            bag.close()
            out.unlink(missing_ok=True)
    return report

"""MCAP recording and reading in the rosbag2 layout: profile ``ros2``, message encoding ``cdr``,
schema encoding ``ros2msg`` (the message definition text followed by the definitions of every
type it uses, each after a line of 80 '=' and ``MSG: pkg/Type``, as rosbag2 writes it).

A bag is written to ``<path>.partial`` and renamed to ``<path>`` only when it is closed with its
summary, so a file named ``*.mcap`` is always complete; closing also happens on an exception
and on Ctrl-C (the writer is a context manager), so an interrupted run leaves a readable bag of
everything recorded up to the interruption.
"""
from __future__ import annotations

import collections
import contextlib
import dataclasses
import os
import re
import struct
import sys
from pathlib import Path
from typing import Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from ev_common import __version__, rosbag2
from ev_common.cdr import BlockPacker, Layout, compile_packer
from ev_common.config import safe_load
from ev_common.jit import jit
from ev_common.mcap_writer import _MESSAGE_FIELDS, OP_CHUNK, OP_MESSAGE, McapWriter
from ev_common.topics import Topic

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80
LIBRARY = f'ev_rig {__version__}'


class BagError(RuntimeError):
    """A bag cannot be written or read as the rig's contract says."""


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / 'share' for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
            if p]
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


def _msg_text(pkg: str, name: str) -> str:
    for share in _share_dirs():
        path = share / pkg / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text()
    raise BagError(f'message definition {pkg}/msg/{name}.msg not found under '
                   f'{", ".join(map(str, _share_dirs()))} (is AMENT_PREFIX_PATH set?)')


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """(pkg, Type) of the non-primitive fields of a .msg text, in order."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or '=' in parts[1] or (len(parts) > 2 and parts[2].startswith('=')):
            continue  # a constant
        base = re.sub(r'(\[.*\]|<=\d+)$', '', parts[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in _PRIMITIVES:
            continue
        if base == 'Header':
            out.append(('std_msgs', 'Header'))
        elif '/' in base:
            p, _, n = base.rpartition('/')
            out.append((p.split('/')[0], n))
        else:
            out.append((pkg, base))
    return out


def message_definition(type_name: str) -> str:
    """The ros2msg schema text of ``pkg/msg/Type`` with all its dependencies."""
    pkg, _, name = type_name.partition('/msg/')
    if not name:
        raise BagError(f'expected a type name like sensor_msgs/msg/JointState, got {type_name!r}')
    text = _msg_text(pkg, name)
    seen: list[tuple[str, str]] = []

    def visit(p: str, n: str) -> None:
        for dep in _field_types(_msg_text(p, n), p):
            if dep not in seen:
                seen.append(dep)
                visit(*dep)

    visit(pkg, name)
    parts = [text]
    for p, n in seen:
        parts.append(f'\n{_SEPARATOR}\nMSG: {p}/{n}\n{_msg_text(p, n)}')
    return ''.join(parts)


class _ReferenceWriter:
    """The ``mcap`` package's Writer behind the lean writer's interface (no tick frames)."""

    def __init__(self, stream, profile: str, library: str, compression: str,
                 chunk_size: int) -> None:
        from mcap.writer import CompressionType, Writer
        kind = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}[compression]
        self._w = Writer(stream, chunk_size=chunk_size, compression=kind)
        self._w.start(profile=profile, library=library)
        self._counts: dict[int, int] = {}
        self._t_min: int | None = None
        self._t_max = 0
        self.register_schema = self._w.register_schema
        self.add_metadata = self._w.add_metadata

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Mapping[str, str] | None = None) -> int:
        cid = self._w.register_channel(topic, message_encoding, schema_id, dict(metadata or {}))
        self._counts[cid] = 0
        return cid

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        self._w.add_message(channel_id, log_time, data, publish_time, sequence=sequence)
        self._counts[channel_id] += 1
        if self._t_min is None or log_time < self._t_min:
            self._t_min = log_time
        if log_time > self._t_max:
            self._t_max = log_time

    def add_frame(self, *_args) -> None:
        raise BagError('tick frames need the lean writer (BagWriter(writer="lean"))')

    add_frames = add_frame

    def totals(self) -> tuple[int, int, int, dict[int, int]]:
        return sum(self._counts.values()), self._t_min or 0, self._t_max, dict(self._counts)

    def finish(self) -> None:
        self._w.finish()


#: The MCAP writers a BagWriter can use: the lean one of the hot path, and the ``mcap``
#: package's reference writer (benchmarks/mcap_writer.py measures both).
WRITERS = ('lean', 'mcap')


class BagWriter:
    """Writes CDR-encoded messages of the given topics to an MCAP file (see module docstring).

    ``write(topic, t_ns, data)`` with the stamp of the message as log and publish time.
    ``metadata``: named string maps stored in the bag (scenario, parameters), so that a bag
    describes the run that made it.

    ``writer``: ``lean`` (ev_common.mcap_writer: ~4.5x cheaper per message, with tick frames;
    the composed runner needs it, three messages per 1 ms tick at tens of times real time,
    where the reference writer would take most of the time) or ``mcap`` (the ``mcap`` package's
    Writer: the recorder node uses it, whose ~4 300 messages per wall second leave its cost
    at a few per cent of a core). Both write the same records; readers see the same bag.
    ``scratch``: a bag read back once and deleted (ev_common.mcap_writer.McapWriter).
    """

    def __init__(self, path: str | Path, topics: Iterable[Topic],
                 metadata: Mapping[str, Mapping[str, str]] | None = None,
                 compression: str = 'zstd', chunk_size: int = 4 * 1024 * 1024,
                 threaded: bool = True, writer: str = 'lean', scratch: bool = False) -> None:
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + '.partial')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if compression not in ('zstd', 'lz4', 'none'):
            raise BagError(f'unknown compression {compression!r}; use zstd, lz4 or none')
        if writer not in WRITERS:
            raise BagError(f'unknown MCAP writer {writer!r}; use {" or ".join(WRITERS)}')
        if scratch and writer != 'lean':
            raise BagError('a scratch bag (no CRCs, no message indexes) needs the lean writer')
        self._file = self.partial_path.open('wb')
        self._writer = McapWriter(self._file, 'ros2', LIBRARY, compression, chunk_size,
                                  threaded=threaded, scratch=scratch) if writer == 'lean' else \
            _ReferenceWriter(self._file, 'ros2', LIBRARY, compression, chunk_size)
        schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics = list(topics)
        for topic in self._topics:
            if topic.type not in schemas:
                schemas[topic.type] = self._writer.register_schema(
                    name=topic.type, encoding='ros2msg',
                    data=message_definition(topic.type).encode())
            try:        # the offered QoS and the type hash, as rosbag2 records them
                meta = rosbag2.channel_metadata(topic, _share_dirs())
            except FileNotFoundError as exc:
                raise BagError(f'{exc} (is AMENT_PREFIX_PATH set?)') from None
            self._channels[topic.name] = self._writer.register_channel(
                topic=topic.name, message_encoding='cdr', schema_id=schemas[topic.type],
                metadata=meta)
        # by channel id (the lean writer counts channels from 0, the mcap package from 1)
        self._sequence = dict.fromkeys(self._channels.values(), 0)
        self._add = self._writer.add_message
        #: a live view (ev_rig.graph.live.LiveView) that also gets every message written, or None
        self.tap = None
        self.topic_of = {cid: name for name, cid in self._channels.items()}
        for name, data in (metadata or {}).items():
            self._writer.add_metadata(name, dict(data))
        self._closed = False

    def channel_id(self, topic: str) -> int:
        try:
            return self._channels[topic]
        except KeyError:
            raise BagError(f'topic {topic!r} was not registered with this bag') from None

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        """Record one message of ``topic`` stamped ``t_ns`` (its sequence number counts from 1
        per topic)."""
        cid = self._channels[topic]
        seq = self._sequence[cid] + 1
        self._sequence[cid] = seq
        self._add(cid, t_ns, data, t_ns, seq)
        if self.tap is not None:
            self.tap.message(topic, t_ns, data)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """One more named string map (what is known only at the end of a run)."""
        if self._closed:
            raise BagError(f'{self.path}: metadata {name!r} after the bag was closed')
        self._writer.add_metadata(name, dict(data))

    def frame(self, messages: Sequence[tuple[str, Layout, int]], tail: bool = False
              ) -> 'TickFrame':
        """A :class:`TickFrame` for ``messages`` = (topic, CDR layout, time slot) in order."""
        return TickFrame(self, messages, tail)

    def close(self) -> Path:
        """Write the summary, close the file and give it its final name."""
        if not self._closed:
            # what ros2 bag reads of a bag it did not write itself: the distribution and the
            # bag's metadata (the counts and times of everything written)
            _n, t_min, t_max, per_channel = self._writer.totals()
            counts = {name: per_channel[cid] for name, cid in self._channels.items()}
            self._writer.add_metadata(rosbag2.RECORD_NAME, rosbag2.metadata_record(
                self.path.name, self._topics, counts, _share_dirs(), t_min, t_max))
            self._closed = True
            self._writer.finish()
            self._file.close()
            os.replace(self.partial_path, self.path)
        return self.path

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class TickFrame:
    """The fixed set of messages written together every tick, encoded with their MCAP record
    heads by one generated ``struct.pack`` (:func:`ev_common.cdr.compile_packer`).

    ``pack(*groups)`` takes, per message in order: its sequence number, (log time, publish
    time), its stamp (sec, nanosec) if it has a header, then its value arrays (as its layout lists
    them); with ``tail`` the last array is a float64 ndarray. ``write(data, times)`` records the
    packed bytes; ``times[slot]`` is the log time of the messages of that slot. The bytes are
    exactly those of writing each message with :meth:`BagWriter.write` (a test checks).
    """

    def __init__(self, bag: BagWriter, messages: Sequence[tuple[str, Layout, int]],
                 tail: bool) -> None:
        heads = []
        entries = []
        rel = 0
        for topic, layout, slot in messages:
            cid = bag.channel_id(topic)
            size = layout.size
            heads.append([('BQH', (OP_MESSAGE, _MESSAGE_FIELDS + size, cid), 0),
                          ('I', None, 0), ('QQ', None, 2)])
            entries.append((cid, slot, rel))
            rel += 9 + _MESSAGE_FIELDS + size
        self.pack = compile_packer([m[1] for m in messages], heads, tail)
        #: ``pack_block(*groups)``: many frames at once, each group with a row per frame
        #: (:class:`ev_common.cdr.BlockPacker`); the frames :meth:`write_block` takes
        self.block = None if tail else BlockPacker([m[1] for m in messages], heads)
        self.pack_block = None if tail else self.block.pack
        self.entries = tuple(entries)
        self.size = rel
        self._add = bag._writer.add_frame
        self._bag = bag

    def write(self, data: bytes, times: tuple) -> None:
        self._add(data, self.entries, times)
        tap = self._bag.tap
        if tap is not None:
            tap.frame(data, self.entries, self._bag.topic_of)

    @property
    def tapped(self) -> bool:
        """Whether a live view gets the frames (it sees each as it is written)."""
        return self._bag.tap is not None

    def write_block(self, data: bytes, times: np.ndarray) -> None:
        """``len(times)`` frames packed by :attr:`pack_block`; ``times[f]`` = frame f's log
        times by slot (int64). The bag is byte for byte that of :meth:`write` per frame."""
        self._bag._writer.add_frames(data, self.size, self.entries, times)
        tap = self._bag.tap
        if tap is not None:
            for f in range(len(times)):
                tap.frame(data[f * self.size:(f + 1) * self.size], self.entries,
                          self._bag.topic_of)


@dataclasses.dataclass
class Bag:
    """A bag read into memory: per topic the (log time ns, CDR bytes) of every message."""

    path: Path
    messages: dict[str, list[tuple[int, bytes]]]
    types: dict[str, str]
    metadata: dict[str, dict[str, str]]

    def topic(self, name: str) -> list[tuple[int, bytes]]:
        if name not in self.messages:
            raise BagError(f'{self.path}: no topic {name!r}; topics: '
                           f'{", ".join(sorted(self.messages))}')
        return self.messages[name]


def read_bag(path: str | Path) -> Bag:
    path = Path(path)
    if not path.is_file():
        partial = path.with_name(path.name + '.partial')
        hint = f' ({partial.name} exists: that run did not finish)' if partial.is_file() else ''
        raise BagError(f'bag not found: {path}{hint}')
    messages: dict[str, list[tuple[int, bytes]]] = collections.defaultdict(list)
    types: dict[str, str] = {}
    with path.open('rb') as f, _damaged_is_named(path):
        reader = make_reader(f)
        header = reader.get_header()
        if header.profile != 'ros2':
            raise BagError(f'{path}: MCAP profile {header.profile!r}, expected ros2')
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            types[channel.topic] = schema.name if schema else ''
            messages[channel.topic].append((message.log_time, message.data))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return Bag(path, dict(messages), types, metadata)


@contextlib.contextmanager
def _damaged_is_named(path: Path):
    """A file the MCAP reader cannot take (cut short, corrupted, not MCAP) is a BagError that
    says so and how to recover what it holds."""
    try:
        yield
    except BagError:
        raise
    except (McapError, EOFError, ValueError, struct.error, OSError) as exc:
        raise BagError(f'{path}: not a whole MCAP file ({type(exc).__name__}: {exc}); '
                       'python -m ev_rig.analyze --salvage recovers what it holds') from None


@jit
def _scan_messages(buf, cids, times, offsets, lengths):
    """Message records (opcode 0x05) of a decompressed MCAP chunk: channel id, log time, data
    offset and length, into the output arrays; returns their count. Other records (schemas,
    channels) are skipped. Little-endian integers are assembled byte by byte (the buffer has no
    alignment)."""
    pos = 0
    n = 0
    end = buf.shape[0]
    while pos + 9 <= end:
        op = buf[pos]
        length = 0
        for k in range(8):
            length |= np.int64(buf[pos + 1 + k]) << (8 * k)
        body = pos + 9
        if op == OP_MESSAGE:
            cids[n] = np.int64(buf[body]) | (np.int64(buf[body + 1]) << 8)
            t = 0
            for k in range(8):
                t |= np.int64(buf[body + 6 + k]) << (8 * k)
            times[n] = t
            offsets[n] = body + _MESSAGE_FIELDS
            lengths[n] = length - _MESSAGE_FIELDS
            n += 1
        pos = body + length
    return n


@jit
def _gather_rows(buf, offsets, out):
    """``out[i] = buf[offsets[i]:offsets[i] + out.shape[1]]``: a topic's messages of one length
    as rows (numpy's fancy index would build an int64 index per byte first, 8x the data)."""
    width = out.shape[1]
    for i in range(offsets.shape[0]):
        o = offsets[i]
        for k in range(width):
            out[i, k] = buf[o + k]


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise BagError(f'unsupported chunk compression {compression!r}')


def iter_topic_blocks(path: str | Path, topics: Iterable[str]
                      ) -> Iterator[tuple[str, np.ndarray, np.ndarray | list[bytes]]]:
    """For each chunk of a finished bag and each wanted topic in it: (topic, log times in ns,
    messages), the messages as a (count, length) uint8 array when they have one length (every
    rig topic: fixed names and sizes) and as a list of bytes otherwise. Chunks come in file
    order, which is log-time order for the rig's writers.

    This is the reader for long runs: it keeps one decompressed chunk at a time and hands the
    caller fixed-layout blocks to decode in one vectorised pass (:mod:`ev_common.cdr`), where
    :func:`read_bag` builds a Python object per message (a 30 min run has 16 million)."""
    for blocks in iter_chunk_blocks(path, topics):
        yield from blocks


def iter_chunk_blocks(path: str | Path, topics: Iterable[str]
                      ) -> Iterator[list[tuple[str, np.ndarray, np.ndarray | list[bytes]]]]:
    """:func:`iter_topic_blocks`' blocks a chunk at a time: the list of one chunk's (a reader
    that must see every topic of a chunk before it acts, ev_rig.analysis.load.iter_run)."""
    wanted = set(topics)
    path = Path(path)
    with path.open('rb') as f:
        with _damaged_is_named(path):
            summary = make_reader(f).get_summary()
        if summary is None or not summary.chunk_indexes:
            raise BagError(f'{path}: no summary with chunk indexes (not a finished bag)')
        by_id = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in wanted}
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            f.seek(ci.chunk_start_offset)
            raw = f.read(ci.chunk_length)
            if raw[0] != OP_CHUNK:
                raise BagError(f'{path}: no chunk at offset {ci.chunk_start_offset}')
            # chunk body: start, end, uncompressed size (u64 x 3), crc (u32), compression
            # (string), records (u64 length + bytes)
            size = struct.unpack_from('<Q', raw, 9 + 16)[0]
            clen = struct.unpack_from('<I', raw, 9 + 28)[0]
            compression = raw[9 + 32:9 + 32 + clen].decode()
            rec_at = 9 + 32 + clen
            rec_len = struct.unpack_from('<Q', raw, rec_at)[0]
            buf = np.frombuffer(_decompress(compression, raw[rec_at + 8:rec_at + 8 + rec_len],
                                            size), dtype=np.uint8)
            cap = buf.shape[0] // (9 + _MESSAGE_FIELDS) + 1
            cids = np.empty(cap, np.int64)
            times = np.empty(cap, np.int64)
            offs = np.empty(cap, np.int64)
            lens = np.empty(cap, np.int64)
            n = _scan_messages(buf, cids, times, offs, lens)
            cids, times, offs, lens = cids[:n], times[:n], offs[:n], lens[:n]
            blocks = []
            for cid, topic in by_id.items():
                sel = np.flatnonzero(cids == cid)
                if sel.size == 0:
                    continue
                ls = lens[sel]
                if np.all(ls == ls[0]):
                    block = np.empty((sel.size, ls[0]), np.uint8)
                    _gather_rows(buf, offs[sel], block)
                    blocks.append((topic, times[sel], block))
                else:
                    blocks.append((topic, times[sel], [buf[o:o + ln].tobytes()
                                                       for o, ln in zip(offs[sel], ls)]))
            yield blocks


def read_topics(path: str | Path, decoders: Mapping[str, Callable]) -> dict[str, list]:
    """Decode the wanted topics of a finished bag chunk by chunk: ``decoders[topic](block)``
    (see :func:`iter_topic_blocks`) returns any value; the result maps each topic to the list of
    (log times, value) of its chunks in order, so only decoded values stay in memory."""
    out: dict[str, list] = {t: [] for t in decoders}
    for topic, times, block in iter_topic_blocks(path, decoders):
        out[topic].append((times, decoders[topic](block)))
    return out


def topic_digests(path: str | Path, until_ns: Mapping[str, int] | None = None
                  ) -> dict[str, tuple[int, str]]:
    """Per topic of a finished bag: (message count, digest of its (log time, bytes) pairs),
    independent of the order the messages were written in (a graph's recorder writes in
    arrival order), in memory flat with the bag's size: two bags hold the same messages on a
    topic exactly when the two agree (up to a 2^-64 chance). ``until_ns[topic]``: only
    messages stamped before it."""
    import hashlib
    with Path(path).open('rb') as f:
        with _damaged_is_named(Path(path)):
            summary = make_reader(f).get_summary()
    topics = sorted({ch.topic for ch in summary.channels.values()}) if summary else []
    acc = {t: [0, 0] for t in topics}
    limits = dict(until_ns or {})
    for topic, times, block in iter_topic_blocks(path, topics):
        rows = block if isinstance(block, list) else [b.tobytes() for b in block]
        limit = limits.get(topic)
        a = acc[topic]
        for t, data in zip(times.tolist(), rows):
            if limit is not None and t >= limit:
                continue
            h = hashlib.blake2b(t.to_bytes(8, 'little') + data, digest_size=8).digest()
            a[0] += 1
            a[1] = (a[1] + int.from_bytes(h, 'little')) % (1 << 64)
    return {t: (n, f'{d:016x}') for t, (n, d) in acc.items() if n}


def ends_early(t_end_s: float, t_run_s: float, why: str) -> str:
    """The problem of a recording that ends before its run's end (one wording everywhere)."""
    return f'the recording ends at t = {t_end_s:.6f} s of {t_run_s:.6f} s ({why})'


def mark_recording(bag: 'BagWriter', problems: Sequence[str]) -> None:
    """Write ``rig.recording`` (complete, problems) into ``bag``, before it is closed: what
    :func:`recording_problems` reads back."""
    import yaml
    bag.add_metadata('rig.recording', {'yaml': yaml.safe_dump(
        {'complete': not problems, 'problems': list(problems)})})


def recording_problems(metadata: Mapping[str, Mapping[str, str]]) -> list[str]:
    """What a bag's ``rig.recording`` metadata (written by the recorder and the composed runner
    when they close the bag) says is missing; empty: the recording is complete (or the bag is
    from before that record, when an incomplete recording was not left behind)."""
    rec = metadata.get('rig.recording')
    if not rec or 'yaml' not in rec:
        return []
    value = safe_load(rec['yaml']) or {}
    return [] if value.get('complete', True) else list(value.get('problems') or ['incomplete'])


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The bag's metadata records (scenario, parameters), from its summary's index."""
    with Path(path).open('rb') as f, _damaged_is_named(Path(path)):
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}

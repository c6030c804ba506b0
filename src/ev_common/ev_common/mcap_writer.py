"""A lean MCAP writer for the rig's hot path (format: https://mcap.dev/spec, version 0).

The ``mcap`` package's writer costs ~4.5x as much per message in Python (benchmarks/
mcap_writer.py); the composed runner writes three messages per 1 ms tick (and three per
vehicle period) at tens of times real time, where it would take most of the run's time, so the
runner keeps this writer (the recorder node,
with a far larger budget per message, uses the package's). This writer does one
``struct.pack`` and three list appends per message, or (:meth:`McapWriter.add_frames`) a few
operations per block of frames, and the rest per chunk: message records go into
compressed chunks, each followed by its message index records; the summary section holds the
schemas, channels, statistics, chunk indexes and metadata indexes, with summary offsets, so
readers (``mcap``, ``mcap-ros2-support``, ``rosbags``) seek and index as usual. Chunk CRCs are
written; the data-section and summary CRCs are 0 ("not computed", as the spec allows). Tests
read its files with all three libraries.

Compression, the message indexes and file output run on a writer thread (zstandard and lz4
release the GIL, and so do the rig's kernels: ev_common.jit), fed in order through a short
queue, so a second core compresses while the simulation runs; the output is the same bytes as a
serial writer's.
"""
from __future__ import annotations

import queue
import struct
import threading
import zlib
from typing import BinaryIO, Mapping

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, \
    0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x07, 0x08, \
    0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

_MESSAGE_HEAD = struct.Struct('<BQHIQQ')      # opcode, length, channel, sequence, log, publish
_MESSAGE_FIELDS = 2 + 4 + 8 + 8


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _string_map(m: Mapping[str, str]) -> bytes:
    body = b''.join(_string(k) + _string(v) for k, v in sorted(m.items()))
    return struct.pack('<I', len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


class McapWriter:
    """``start`` is implicit; call :meth:`finish` once at the end (it writes the summary)."""

    def __init__(self, stream: BinaryIO, profile: str, library: str, compression: str = 'zstd',
                 chunk_size: int = 4 * 1024 * 1024, zstd_level: int = 1,
                 threaded: bool = True, scratch: bool = False) -> None:
        if compression == 'zstd':
            import zstandard
            self._compress = zstandard.ZstdCompressor(level=zstd_level).compress
        elif compression == 'lz4':
            import lz4.frame
            self._compress = lz4.frame.compress
        elif compression in ('', 'none'):
            compression = ''
            self._compress = None
        else:
            raise ValueError(f'unknown MCAP compression {compression!r}: zstd, lz4 or none')
        self._stream = stream
        #: a file read back once, by chunk, and deleted (a sweep's run that keeps no bag):
        #: without chunk CRCs (0, MCAP's "not computed") and message indexes (optional in
        #: MCAP: readers that seek by time use them; the rig's analysis reads whole chunks)
        self._scratch = scratch
        self._compression = compression
        self._chunk_size = chunk_size
        self._offset = 0
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._metadata_index: list[bytes] = []
        self._chunk_index: list[bytes] = []
        self._channel_counts: dict[int, int] = {}
        self._message_count = 0
        self._t_min = None
        self._t_max = 0
        self._chunk_count = 0
        self._reset_chunk()
        # up to 8 chunks (32 MB) in flight: the simulation blocks only when the writer is
        # that far behind
        self._queue: queue.Queue = queue.Queue(maxsize=8)
        self._error: BaseException | None = None
        self._thread = None
        if threaded:
            self._thread = threading.Thread(target=self._work, name='mcap-writer', daemon=True)
            self._thread.start()
        self._submit(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))

    # --- writer thread: owns the stream and the file offset ----------------------------------
    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._offset += len(data)

    def _handle(self, item) -> None:
        if isinstance(item, bytes):
            self._write(item)
        elif isinstance(item, tuple) and item[0] == 'metadata':
            _tag, name, rec = item
            self._metadata_index.append(_record(
                OP_METADATA_INDEX, struct.pack('<QQ', self._offset, len(rec)) + _string(name)))
            self._write(rec)
        else:
            self._write_chunk(*item)

    def _work(self) -> None:
        try:
            while True:
                item = self._queue.get()
                if item is None:
                    return
                self._handle(item)
        except BaseException as exc:  # re-raised on the caller's thread
            self._error = exc
            while self._queue.get() is not None:
                pass

    def _submit(self, item) -> None:
        if self._error is not None:
            raise OSError(f'MCAP writer failed: {self._error!r}') from self._error
        if self._thread is None:
            if item is not None:
                self._handle(item)
        else:
            self._queue.put(item)

    def _reset_chunk(self) -> None:
        self._parts: list[bytes] = []
        self._chunk_len = 0
        # the chunk's message index: the single messages' (channel, log time, offset) in
        # three lists; per block of frames its offset, frame size, entries and times
        self._cids: list[int] = []
        self._times: list[int] = []
        self._offsets: list[int] = []
        self._blocks: list[tuple[int, int, tuple, np.ndarray]] = []
        self._c_min = None
        self._c_max = 0

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1          # 0 means "no schema"
        rec = _record(OP_SCHEMA, struct.pack('<H', sid) + _string(name) + _string(encoding)
                      + struct.pack('<I', len(data)) + data)
        self._schemas.append(rec)
        self._submit(rec)
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: Mapping[str, str] | None = None) -> int:
        cid = len(self._channels)
        rec = _record(OP_CHANNEL, struct.pack('<HH', cid, schema_id) + _string(topic)
                      + _string(message_encoding) + _string_map(metadata or {}))
        self._channels.append(rec)
        self._channel_counts[cid] = 0
        self._submit(rec)
        return cid

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._submit(('metadata', name, _record(OP_METADATA, _string(name) + _string_map(data))))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        self._cids.append(channel_id)
        self._times.append(log_time)
        self._offsets.append(self._chunk_len)
        self._parts.append(_MESSAGE_HEAD.pack(OP_MESSAGE, _MESSAGE_FIELDS + len(data), channel_id,
                                              sequence, log_time, publish_time))
        self._parts.append(data)
        self._chunk_len += 9 + _MESSAGE_FIELDS + len(data)
        self._channel_counts[channel_id] += 1
        self._grown(log_time, log_time)

    def add_frame(self, data: bytes, entries: tuple, times: tuple) -> None:
        """Several complete message records at once (see :class:`ev_common.bag.TickFrame`).

        ``entries``: (channel id, index into ``times``, offset of the record in ``data``) per
        message, in order; ``times``: the log times the entries refer to.
        """
        base = self._chunk_len
        counts = self._channel_counts
        for cid, slot, rel in entries:
            self._cids.append(cid)
            self._times.append(times[slot])
            self._offsets.append(base + rel)
            counts[cid] += 1
        self._parts.append(data)
        self._chunk_len += len(data)
        self._grown(min(times), max(times))

    def add_frames(self, data: bytes, frame_size: int, entries: tuple, times: np.ndarray
                   ) -> None:
        """``len(times)`` frames of ``frame_size`` bytes each, back to back in ``data``, each
        laid out as ``entries`` says (as :meth:`add_frame`); ``times[f]`` are frame f's log
        times (int64, one column per slot). The file is byte for byte that of calling
        :meth:`add_frame` once per frame (a chunk still closes after the frame that fills it),
        at the cost of a few array operations for the whole block."""
        n = len(times)
        start = 0
        while start < n:
            # the frames this chunk takes: up to the first whose end reaches the chunk size
            room = self._chunk_size - self._chunk_len
            stop = min(n, start + max(1, -(-room // frame_size)))
            part = data if stop - start == n else data[start * frame_size:stop * frame_size]
            self._add_block(part, frame_size, entries, times[start:stop])
            start = stop

    def _add_block(self, data, frame_size: int, entries: tuple, times: np.ndarray) -> None:
        n = len(times)
        # the block's index is expanded on the writer thread, when its chunk is written
        self._blocks.append((self._chunk_len, frame_size, entries, np.array(times)))
        counts = self._channel_counts
        for cid, _slot, _rel in entries:
            counts[cid] += n
        self._parts.append(data)
        self._chunk_len += n * frame_size
        self._grown(int(times.min()), int(times.max()))

    def _grown(self, t_lo: int, t_hi: int) -> None:
        """The open chunk took messages logged from t_lo to t_hi: its time range, and it
        closes once it holds the chunk size."""
        if self._c_min is None or t_lo < self._c_min:
            self._c_min = t_lo
        if t_hi > self._c_max:
            self._c_max = t_hi
        if self._chunk_len >= self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        if not self._parts:
            return
        n = len(self._cids) + sum(len(t) * len(e) for _o, _s, e, t in self._blocks)
        self._message_count += n
        self._chunk_count += 1
        self._t_min = self._c_min if self._t_min is None else min(self._t_min, self._c_min)
        self._t_max = max(self._t_max, self._c_max)
        self._submit((self._parts, (self._cids, self._times, self._offsets, self._blocks),
                      self._c_min, self._c_max))
        self._reset_chunk()

    @staticmethod
    def _message_indexes(index: tuple) -> list[tuple[int, bytes]]:
        """Per channel (ascending) its (log time, offset) pairs in the order the messages were
        added, which is the order of their offsets in the chunk."""
        cids, times, offsets, blocks = index
        parts = [(np.array(cids, dtype=np.int64), np.array(times, dtype=np.int64),
                  np.array(offsets, dtype=np.int64))]
        # the blocks of one frame layout at once (a chunk holds thousands of them)
        layouts: dict[tuple, list] = {}
        for block in blocks:
            layouts.setdefault((block[1], block[2]), []).append(block)
        for (frame_size, entries), group in layouts.items():
            e_cids, slots, rel = (np.array(c, dtype=np.int64) for c in zip(*entries))
            sizes = np.array([len(b[3]) for b in group], dtype=np.int64)
            first = np.repeat(np.cumsum(sizes) - sizes, sizes)
            frame_base = (np.repeat(np.array([b[0] for b in group], dtype=np.int64), sizes)
                          + frame_size * (np.arange(int(sizes.sum()), dtype=np.int64) - first))
            block_times = np.concatenate([b[3] for b in group])
            parts.append((np.tile(e_cids, len(frame_base)), block_times[:, slots].reshape(-1),
                          (frame_base[:, None] + rel).reshape(-1)))
        cids, times, offsets = (np.concatenate(a) for a in zip(*parts))
        if not len(cids):
            return []
        order = np.lexsort((offsets, cids))
        cids, pairs = cids[order], np.stack((times[order], offsets[order]), axis=1)
        bounds = np.flatnonzero(np.diff(cids)) + 1
        return [(int(c[0]), p.astype('<u8').tobytes())
                for c, p in zip(np.split(cids, bounds), np.split(pairs, bounds))]

    def _write_chunk(self, parts: list, index: tuple, c_min: int, c_max: int) -> None:
        # one write per chunk: each call that releases the GIL (write, compress, crc32) costs
        # this thread a wait for the simulation's next release of it. The chunk's records are
        # joined once, then once more with the chunk's head and index (not three times over).
        raw = b''.join(parts)
        size, crc = len(raw), 0 if self._scratch else zlib.crc32(raw)
        data = self._compress(raw) if self._compress else raw
        size_data = len(data)
        head = (struct.pack('<QQQI', c_min, c_max, size, crc) + _string(self._compression)
                + struct.pack('<Q', size_data))
        chunk_start = self._offset
        records = [struct.pack('<BQ', OP_CHUNK, len(head) + size_data), head, data]
        chunk_len = 9 + len(head) + size_data
        index_start = at = chunk_start + chunk_len
        offsets = []
        for cid, pairs in [] if self._scratch else self._message_indexes(index):
            offsets.append(struct.pack('<HQ', cid, at))
            records.append(_record(OP_MESSAGE_INDEX, struct.pack('<HI', cid, len(pairs))
                                   + pairs))
            at += len(records[-1])
        self._write(b''.join(records))
        offsets_b = b''.join(offsets)
        self._chunk_index.append(_record(OP_CHUNK_INDEX, struct.pack(
            '<QQQQ', c_min, c_max, chunk_start, chunk_len)
            + struct.pack('<I', len(offsets_b)) + offsets_b
            + struct.pack('<Q', self._offset - index_start) + _string(self._compression)
            + struct.pack('<QQ', size_data, size)))

    def totals(self) -> tuple[int, int, int, dict[int, int]]:
        """(messages, first log time, last log time, messages per channel id) so far; flushes
        the open chunk, so call it only when no more messages come (a bag's last metadata)."""
        if self._parts:
            self._finish_chunk()
        return (self._message_count, self._t_min or 0, self._t_max, dict(self._channel_counts))

    def finish(self) -> None:
        """Flush the last chunk, wait for the writer thread, write the summary and footer."""
        self._finish_chunk()
        self._submit(None)
        if self._thread is not None:
            self._thread.join()
        if self._error is not None:
            raise OSError(f'MCAP writer failed: {self._error!r}') from self._error
        self._write(_record(OP_DATA_END, struct.pack('<I', 0)))
        summary_start = self._offset
        counts = b''.join(struct.pack('<HQ', c, n)
                          for c, n in sorted(self._channel_counts.items()))
        stats = _record(OP_STATISTICS, struct.pack(
            '<QHIIIIQQ', self._message_count, len(self._schemas), len(self._channels), 0,
            len(self._metadata_index), self._chunk_count, self._t_min or 0, self._t_max)
            + struct.pack('<I', len(counts)) + counts)
        groups = []
        for opcode, records in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                                (OP_STATISTICS, [stats]), (OP_CHUNK_INDEX, self._chunk_index),
                                (OP_METADATA_INDEX, self._metadata_index)):
            if records:
                start = self._offset
                self._write(b''.join(records))
                groups.append((opcode, start, self._offset - start))
        offset_start = self._offset
        for opcode, start, length in groups:
            self._write(_record(OP_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, start, length)))
        self._write(_record(OP_FOOTER, struct.pack('<QQI', summary_start, offset_start, 0)))
        self._write(MAGIC)
        self._stream.flush()

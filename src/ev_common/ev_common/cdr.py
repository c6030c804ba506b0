"""CDR (little-endian, XCDR1 as ROS 2 writes it) encoding and decoding of the rig's messages.

The rig publishes only fixed-shape messages (the channel names of a topic never change within a
run), so each message type is described once as a :class:`Layout` (struct pieces with the
alignment padding in place) and encoded by one ``pack`` call, about 1 us instead of ~19 us to
build and serialise an rclpy message; :func:`compile_packer` packs a whole tick's messages,
with their MCAP record heads, in one call. Padding bytes are zero (Fast CDR leaves them
undefined). Tests check the encoding against ``rclpy.serialization``.

CDR rules used: a 4-byte encapsulation header (00 01 00 00: CDR little endian); then each field
aligned to its own size relative to the end of that header; strings are uint32 length (with the
terminating NUL) + bytes + NUL; sequences are uint32 count + elements.
"""
from __future__ import annotations

import re
import struct
from typing import Callable, Sequence

import numpy as np

ENCAPSULATION = b'\x00\x01\x00\x00'
NS_PER_S = 1_000_000_000


class Layout:
    """A message's CDR bytes as a sequence of ``struct`` pieces: constants (the encapsulation
    header, fixed strings, sequence counts, padding) and variable groups (the stamp, value
    arrays). Alignment is tracked relative to the end of the encapsulation header.

    ``items``: (format, constant values or None, number of variable values; 0 for a group
    that is a single scalar rather than a sequence of values).
    """

    def __init__(self) -> None:
        self.items: list[tuple[str, tuple | None, int]] = [('4s', (ENCAPSULATION,), 0)]
        self.offset = 0

    def _pad(self, n: int) -> None:
        pad = (-self.offset) % n
        if pad:
            self.items.append((f'{pad}x', (), 0))
            self.offset += pad

    def const(self, code: str, size: int, *values) -> None:
        self._pad(size)
        self.items.append((f'{len(values)}{code}', values, 0))
        self.offset += size * len(values)

    def string(self, s: str) -> None:
        data = s.encode() + b'\x00'
        self.const('I', 4, len(data))
        self.items.append((f'{len(data)}s', (data,), 0))
        self.offset += len(data)

    def var(self, fmt: str, count: int, align: int, nbytes: int) -> None:
        self._pad(align)
        self.items.append((fmt, None, count))
        self.offset += nbytes

    def stamp(self) -> None:
        """builtin_interfaces/Time: int32 sec, uint32 nanosec (one variable group of 2)."""
        self.var('iI', 2, 4, 8)

    def f64_sequence(self, n: int) -> None:
        """sequence<float64> of fixed length n: the count, then n values (a variable group)."""
        self.const('I', 4, n)
        if n:
            self.var(f'{n}d', n, 8, 8 * n)

    @property
    def size(self) -> int:
        return struct.calcsize('<' + ''.join(f for f, _c, _n in self.items))


def joint_state_layout(names: Sequence[str], frame_id: str, n_position: int, n_velocity: int,
                       n_effort: int) -> Layout:
    lay = Layout()
    lay.stamp()
    lay.string(frame_id)
    lay.const('I', 4, len(names))
    for n in names:
        lay.string(n)
    for n in (n_position, n_velocity, n_effort):
        lay.f64_sequence(n)
    return lay


def joint_trajectory_layout(names: Sequence[str], n_velocities: int, n_accelerations: int
                            ) -> Layout:
    """trajectory_msgs/msg/JointTrajectory with one point: no positions or efforts, the
    point's velocities and accelerations, time_from_start 0."""
    lay = Layout()
    lay.stamp()
    lay.string('')
    lay.const('I', 4, len(names))
    for n in names:
        lay.string(n)
    lay.const('I', 4, 1)                  # one point
    for n in (0, n_velocities, n_accelerations, 0):
        lay.f64_sequence(n)
    lay.const('i', 4, 0)                  # time_from_start: sec, nanosec
    lay.const('I', 4, 0)
    return lay


def multi_array_layout(row_label: str, column_label: str, rows: int, columns: int) -> Layout:
    lay = Layout()
    lay.const('I', 4, 2)
    for label, size, stride in ((row_label, rows, rows * columns),
                                (column_label, columns, columns)):
        lay.string(label)
        lay.const('I', 4, size, stride)
    lay.const('I', 4, 0)     # data_offset
    lay.f64_sequence(rows * columns)
    return lay


def clock_layout() -> Layout:
    lay = Layout()
    lay.stamp()
    return lay


def compile_packer(layouts: Sequence[Layout], heads: Sequence[tuple] = (),
                   tail: bool = False):
    """One function that packs several messages (each optionally preceded by a constant-prefixed
    record head, e.g. an MCAP message record) in one ``struct.pack`` call.

    ``heads[i]`` = items as in :class:`Layout` put before message i (may be empty). The packer
    takes one argument per variable group, in order (head groups, then the message's groups);
    with ``tail`` the last group of the last message is a float64 ndarray appended as raw bytes
    (no per-value packing). Generated code, so the per-call cost is one Python call and one
    pack: the rig encodes ten messages per tick this way.
    """
    fmt = ['<']
    consts: list[bytes] = []
    args: list[str] = []
    expr: list[str] = []
    run_fmt: list[str] = []
    run_values: list = []
    n_groups = 0

    def flush_consts() -> None:
        # a run of constants (padding included) is rendered once, to one bytes field
        if run_fmt:
            block = struct.pack('<' + ''.join(run_fmt), *run_values)
            consts.append(block)
            fmt.append(f'{len(block)}s')
            expr.append(f'C[{len(consts) - 1}]')
            run_fmt.clear()
            run_values.clear()

    items = []
    for i, lay in enumerate(layouts):
        if heads:
            items.extend(heads[i])
        items.extend(lay.items)
    tail_item = None
    if tail:
        tail_item = items.pop()
        if tail_item[1] is not None or not tail_item[0].endswith('d'):
            raise ValueError('the tail must be a float64 array group')
    for f, c, n in items:
        if c is None:
            flush_consts()
            fmt.append(f)
            name = f'g{n_groups}'
            n_groups += 1
            args.append(name)
            expr.append(name if n == 0 else f'*{name}')
        else:
            run_fmt.append(f)
            run_values.extend(c)
    flush_consts()
    if tail_item is not None:
        args.append('tail')
    packer = struct.Struct(''.join(fmt))
    body = f'S.pack({", ".join(expr)})' + (' + tail.tobytes()' if tail_item else '')
    src = f'def pack({", ".join(args)}):\n    return {body}\n'
    ns = {'S': packer, 'C': consts}
    exec(compile(src, '<ev_common.cdr packer>', 'exec'), ns)  # noqa: S102 (generated above)
    return ns['pack']


_NUMPY_CODES = {'B': 'u1', 'H': '<u2', 'I': '<u4', 'i': '<i4', 'Q': '<u8', 'q': '<i8',
                'd': '<f8'}


class BlockPacker:
    """:func:`compile_packer`'s frame for many frames at once: ``pack(*groups)`` takes each
    variable group as an array with one row per frame (a scalar group: shape (n,); a group of
    k values: (n, k)) and returns the n frames back to back, each byte for byte what
    ``compile_packer(layouts, heads)(*row)`` packs (a test checks). The frames are one numpy
    structured array (the constants in a template row, a field per variable piece at its
    offset), so the cost is a few array copies per group for the whole block instead of one
    Python call per frame.
    """

    def __init__(self, layouts: Sequence[Layout], heads: Sequence[tuple] = ()) -> None:
        items = []
        for i, lay in enumerate(layouts):
            if heads:
                items.extend(heads[i])
            items.extend(lay.items)
        names, formats, offsets = [], [], []
        #: per variable group: its fields as (name, first column, columns)
        self._groups: list[list[tuple[str, int, int]]] = []
        #: per variable group: its pieces as (offset in the frame, struct code, values), for
        #: compiled writers of the same frames (ev_rig.compose.tick.TickFrames)
        self.pieces: list[list[tuple[int, str, int]]] = []
        consts: list[tuple[int, bytes]] = []
        offset = 0
        for f, c, n in items:
            size = struct.calcsize('<' + f)
            if c is not None:
                consts.append((offset, struct.pack('<' + f, *c)))
            else:
                runs: list[list] = []       # runs of one code: 'QQ' is one field of 2
                for count, code in re.findall(r'(\d*)([a-zA-Z])', f):
                    if runs and runs[-1][0] == code:
                        runs[-1][1] += int(count or 1)
                    else:
                        runs.append([code, int(count or 1)])
                fields, column, at = [], 0, offset
                self.pieces.append([])
                for code, count in runs:
                    self.pieces[-1].append((at, code, count))
                    name = f'g{len(self._groups)}_{len(fields)}'
                    names.append(name)
                    formats.append((_NUMPY_CODES[code], (count,)) if n else _NUMPY_CODES[code])
                    offsets.append(at)
                    fields.append((name, column, count))
                    column += count
                    at += struct.calcsize(f'<{count}{code}')
                self._groups.append(fields)
            offset += size
        self.size = offset
        self.dtype = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                               'itemsize': offset})
        template = bytearray(offset)
        for at, block in consts:
            template[at:at + len(block)] = block
        #: one frame with every constant in place (zeros where the values go)
        self.template = np.frombuffer(bytes(template), dtype=np.uint8)

    def pack(self, *groups) -> bytes:
        n = len(groups[0])
        raw = np.empty((n, self.size), dtype=np.uint8)
        raw[:] = self.template
        frames = raw.reshape(-1).view(self.dtype)
        for fields, values in zip(self._groups, groups, strict=True):
            values = np.asarray(values)
            if len(fields) == 1 and (values.ndim == 1 or fields[0][2] == values.shape[1]):
                frames[fields[0][0]] = values
            else:
                for name, column, count in fields:
                    frames[name] = values[:, column:column + count].reshape(
                        frames[name].shape)
        return raw.tobytes()


def split_stamp(t_ns: int) -> tuple[int, int]:
    return t_ns // NS_PER_S, t_ns % NS_PER_S


class JointStateEncoder:
    """sensor_msgs/msg/JointState with fixed names, frame_id and array lengths.

    ``encode(t_ns, position, velocity, effort)``: each array has the length given here (0: the
    field is an empty sequence and its argument is ignored).
    """

    def __init__(self, names: Sequence[str], frame_id: str = '', n_position: int = 0,
                 n_velocity: int = 0, n_effort: int = 0) -> None:
        self.layout = joint_state_layout(names, frame_id, n_position, n_velocity, n_effort)
        self.lengths = (n_position, n_velocity, n_effort)
        self.names = tuple(names)
        self.frame_id = frame_id
        self._pack = compile_packer([self.layout])

    def encode(self, t_ns: int, position: Sequence[float] = (), velocity: Sequence[float] = (),
               effort: Sequence[float] = ()) -> bytes:
        groups = [a for a, n in zip((position, velocity, effort), self.lengths) if n]
        return self._pack(split_stamp(t_ns), *groups)


class JointTrajectoryEncoder:
    """trajectory_msgs/msg/JointTrajectory of one point with fixed joint names
    (:func:`joint_trajectory_layout`): ``encode(t_ns, velocities, accelerations)``."""

    def __init__(self, names: Sequence[str]) -> None:
        self.layout = joint_trajectory_layout(names, len(names), len(names))
        self.names = tuple(names)
        self._pack = compile_packer([self.layout])

    def encode(self, t_ns: int, velocities: Sequence[float],
               accelerations: Sequence[float]) -> bytes:
        return self._pack(split_stamp(t_ns), velocities, accelerations)


class Float64MultiArrayEncoder:
    """std_msgs/msg/Float64MultiArray of a 2-D (rows x columns) array, row-major.

    Layout: dim[0] = (row_label, rows, rows * columns), dim[1] = (column_label, columns,
    columns), data_offset 0. The column label carries the comma-separated column names, so a
    bag is self-describing.
    """

    def __init__(self, row_label: str, column_label: str, columns: int) -> None:
        self.row_label = row_label
        self.column_label = column_label
        self.columns = columns
        self._packers: dict[int, Callable] = {}

    def layout(self, rows: int) -> Layout:
        return multi_array_layout(self.row_label, self.column_label, rows, self.columns)

    def encode(self, array: np.ndarray) -> bytes:
        rows = array.shape[0]
        pack = self._packers.get(rows)
        if pack is None:
            pack = self._packers[rows] = compile_packer([self.layout(rows)], tail=True)
        return pack(np.ascontiguousarray(array, dtype='<f8'))


_CLOCK = struct.Struct('<iI')


def encode_clock(t_ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock."""
    return ENCAPSULATION + _CLOCK.pack(*split_stamp(t_ns))



def encode_relay(frames: Sequence[tuple[str, bytes]]) -> bytes:
    """std_msgs/msg/UInt8MultiArray carrying serialized messages (the plant's relay to the
    recorder, ev_common.topics.EXCHANGE_TOPIC): ``data`` is the messages one after the other;
    dim[i] = (the topic of message i, its length, its offset in data), data_offset 0."""
    out = bytearray(ENCAPSULATION)
    out += struct.pack('<I', len(frames))
    offset = 0
    for topic, msg in frames:
        label = topic.encode() + b'\x00'
        out += struct.pack('<I', len(label)) + label
        out += b'\x00' * ((-(len(out) - 4)) % 4)
        out += struct.pack('<II', len(msg), offset)
        offset += len(msg)
    out += struct.pack('<II', 0, offset)        # data_offset, the data's count
    for _topic, msg in frames:
        out += msg
    return bytes(out)

# --- decoding (the analysis reads bags through these; any bag, any channel names) -------------
class _Reader:
    __slots__ = ('buf', 'pos')

    def __init__(self, data: bytes) -> None:
        if data[:2] != b'\x00\x01':
            raise ValueError('not little-endian CDR (encapsulation header '
                             f'{data[:4].hex()})')
        self.buf = memoryview(data)[4:]
        self.pos = 0

    def align(self, n: int) -> None:
        self.pos += (-self.pos) % n

    def u32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from('<I', self.buf, self.pos)
        self.pos += 4
        return v

    def i32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from('<i', self.buf, self.pos)
        self.pos += 4
        return v

    def string(self) -> str:
        n = self.u32()
        s = bytes(self.buf[self.pos:self.pos + n - 1]).decode()
        self.pos += n
        return s

    def f64_seq(self) -> np.ndarray:
        n = self.u32()
        if n:
            self.align(8)
        a = np.frombuffer(self.buf, dtype='<f8', count=n, offset=self.pos)
        self.pos += 8 * n
        return a


def decode_joint_state(data: bytes) -> tuple[int, str, list[str], np.ndarray, np.ndarray,
                                             np.ndarray]:
    """(t_ns, frame_id, names, position, velocity, effort)."""
    r = _Reader(data)
    sec = r.i32()
    nsec = r.u32()
    frame = r.string()
    names = [r.string() for _ in range(r.u32())]
    return (sec * NS_PER_S + nsec, frame, names, r.f64_seq(), r.f64_seq(), r.f64_seq())


def decode_joint_trajectory(data: bytes) -> tuple[int, str, list[str], list[tuple]]:
    """(t_ns, frame_id, joint_names, points), each point (positions, velocities,
    accelerations, effort, time_from_start in ns)."""
    r = _Reader(data)
    sec = r.i32()
    nsec = r.u32()
    frame = r.string()
    names = [r.string() for _ in range(r.u32())]
    points = []
    for _ in range(r.u32()):
        arrays = [r.f64_seq() for _ in range(4)]
        d_sec = r.i32()
        points.append((*arrays, d_sec * NS_PER_S + r.u32()))
    return sec * NS_PER_S + nsec, frame, names, points


def decode_joint_trajectories(block: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray,
                                                          np.ndarray]:
    """Many one-point JointTrajectory messages of one topic and one length, as a (messages,
    bytes) uint8 array (:func:`ev_common.bag.read_topics`): (t_ns, joint_names, the point's
    velocities and accelerations, one row per message), in one vectorised pass."""
    first = block[0].tobytes()
    _t, _frame, names, points = decode_joint_trajectory(first)
    if len(points) != 1:
        raise ValueError(f'expected one-point JointTrajectory messages, got {len(points)} points')
    offsets = _sequence_offsets(first, 4, point=True)
    head_end = offsets[0][0]
    if not np.all(block[:, 12:head_end] == block[0, 12:head_end]):
        raise ValueError('JointTrajectory messages of one topic have different joint names')
    vel, acc = (block[:, off:off + 8 * cnt].copy().view('<f8') for off, cnt in offsets[1:3])
    return _block_stamps_ns(block), names, vel, acc


def _sequence_offsets(data: bytes, n: int, point: bool = False) -> list[tuple[int, int]]:
    """(offset in the message, count) of the ``n`` float64 sequences after the header
    (stamp, frame_id) and the names of a JointState, or (``point``) of the first point of a
    JointTrajectory."""
    r = _Reader(data)
    r.i32(), r.u32(), r.string()
    for _ in range(r.u32()):
        r.string()
    if point:
        r.u32()
    offsets = []
    for _ in range(n):
        cnt = r.u32()
        if cnt:
            r.align(8)
        offsets.append((4 + r.pos, cnt))
        r.pos += 8 * cnt
    return offsets


def _block_stamps_ns(raw: np.ndarray) -> np.ndarray:
    """The header stamps (ns) of a (messages, bytes) block of messages that start with one."""
    sec = raw[:, 4:8].copy().view('<i4').ravel().astype(np.int64)
    nsec = raw[:, 8:12].copy().view('<u4').ravel().astype(np.int64)
    return sec * NS_PER_S + nsec


class JointStateDecoder:
    """:func:`decode_joint_state` for one topic's stream, whose frame_id, names and array lengths
    rarely change: once a layout is seen, a message with the same bytes between its stamp and its
    first value (frame_id, names, the first count), the same length and the same later counts
    is read by offsets alone (the names are not parsed again: ~1 us instead of ~13 us for a
    command). The names list returned is shared between calls; do not change it."""

    __slots__ = ('_length', '_head_end', '_head', '_counts', '_result_head', '_arrays')

    def __init__(self) -> None:
        self._length = -1

    def decode(self, data: bytes) -> tuple[int, str, list[str], np.ndarray, np.ndarray,
                                           np.ndarray]:
        if (len(data) == self._length and data[12:self._head_end] == self._head
                and all(data[o:o + 4] == c for o, c in self._counts)):
            sec, nsec = _STAMP.unpack_from(data, 4)
            frame, names = self._result_head
            a = [np.frombuffer(data, dtype='<f8', count=n, offset=off) for off, n in self._arrays]
            return sec * NS_PER_S + nsec, frame, names, a[0], a[1], a[2]
        result = decode_joint_state(data)
        r = _Reader(data)
        r.i32(), r.u32(), r.string()
        for _ in range(r.u32()):
            r.string()
        arrays, counts = [], []
        for _ in range(3):
            r.align(4)
            counts.append((4 + r.pos, bytes(data[4 + r.pos:8 + r.pos])))
            n = r.u32()
            if n:
                r.align(8)
            arrays.append((4 + r.pos, n))
            r.pos += 8 * n
        self._head_end = counts[0][0] + 4
        self._head = bytes(data[12:self._head_end])
        self._counts = tuple(counts[1:])
        self._arrays = tuple(arrays)
        self._result_head = (result[1], result[2])
        self._length = len(data)
        return result


_STAMP = struct.Struct('<iI')


def decode_float64_multi_array(data: bytes) -> tuple[list[tuple[str, int, int]], np.ndarray]:
    """(dims as (label, size, stride), data reshaped to the dims' sizes)."""
    r = _Reader(data)
    dims = []
    for _ in range(r.u32()):
        label = r.string()
        dims.append((label, r.u32(), r.u32()))
    offset = r.u32()
    flat = r.f64_seq()[offset:]
    shape = tuple(d[1] for d in dims)
    return dims, flat.reshape(shape) if shape and int(np.prod(shape)) == flat.size else flat



def decode_relay(data: bytes) -> list[tuple[str, bytes]]:
    """The (topic, serialized message) pairs of an :func:`encode_relay` message, in order. A
    message whose dims do not tile its data is a ValueError (a torn or foreign message)."""
    r = _Reader(data)
    dims = []
    try:
        for _ in range(r.u32()):
            label = r.string()
            dims.append((label, r.u32(), r.u32()))
        r.u32()                                    # data_offset
        n = r.u32()
    except struct.error:
        raise ValueError(f'relay message: cut short in its layout ({len(data)} bytes, '
                         f'{len(dims)} dims read)') from None
    start = 4 + r.pos
    # Fast CDR may end a message with up to 3 bytes of alignment slack
    if not 0 <= len(data) - start - n <= 3:
        raise ValueError(f'relay message: {len(data) - start} data bytes, its count says {n}')
    frames, expected = [], 0
    for topic, size, offset in dims:
        if offset != expected or offset + size > n:
            raise ValueError(f'relay message: {topic} at bytes {offset}..{offset + size} of '
                             f'{n}, expected at {expected}')
        frames.append((topic, data[start + offset:start + offset + size]))
        expected = offset + size
    if expected != n:
        raise ValueError(f'relay message: its messages hold {expected} of {n} data bytes')
    return frames

def decode_clock(data: bytes) -> int:
    r = _Reader(data)
    sec = r.i32()
    return sec * NS_PER_S + r.u32()


def decode_joint_states(datas: Sequence[bytes] | np.ndarray
                        ) -> tuple[np.ndarray, str, list[str], np.ndarray, np.ndarray,
                                   np.ndarray]:
    """Many JointState messages of one topic: (t_ns, frame_id, names, position, velocity,
    effort) with one row per message. ``datas``: the messages' bytes, or a (messages, bytes)
    uint8 array of messages of one length (:func:`ev_common.bag.read_topics`). Messages of the
    same length and names (a rig topic) are decoded in one vectorised pass; otherwise message by
    message (names must agree)."""
    block = isinstance(datas, np.ndarray)
    n = len(datas)
    if n == 0:
        raise ValueError('no messages to decode')
    first = datas[0].tobytes() if block else datas[0]
    t0, frame, names, pos, vel, eff = decode_joint_state(first)
    length = len(first)
    if block or all(len(d) == length for d in datas):
        # same length and same names: every field sits at the same offset in every message
        offsets = _sequence_offsets(first, 3)
        raw = datas if block else np.frombuffer(b''.join(datas), dtype=np.uint8).reshape(
            n, length)
        head = raw[0, 12:offsets[0][0]]
        if not np.all(raw[:, 12:offsets[0][0]] == head):
            raise ValueError('JointState messages of one topic have different names')
        arrays = [raw[:, off:off + 8 * cnt].copy().view('<f8') for off, cnt in offsets]
        return _block_stamps_ns(raw), frame, names, arrays[0], arrays[1], arrays[2]
    rows = [decode_joint_state(d) for d in datas]
    if any(r[2] != names for r in rows):
        raise ValueError('JointState messages of one topic have different names')
    return (np.array([r[0] for r in rows]), frame, names, np.array([r[3] for r in rows]),
            np.array([r[4] for r in rows]), np.array([r[5] for r in rows]))


def decode_float64_multi_arrays(block: np.ndarray) -> tuple[list[tuple[str, int, int]],
                                                            np.ndarray]:
    """Many Float64MultiArray messages of one shape, as a (messages, bytes) uint8 array: (the
    first message's dims, the data of all of them stacked along the first dimension)."""
    dims, first = decode_float64_multi_array(block[0].tobytes())
    n_values = first.size
    start = block.shape[1] - 8 * n_values
    data = block[:, start:].copy().view('<f8')
    return dims, data.reshape((-1,) + first.shape[1:]) if first.ndim > 1 else data.ravel()

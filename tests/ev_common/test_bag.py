"""MCAP files of the rig's lean writer open and decode with three independent readers
(mcap, mcap-ros2-support, rosbags); schemas are the rosbag2 ros2msg texts; a tick frame writes
the same bytes as message-by-message writing; an interrupted writer leaves no *.mcap."""
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ev_common.bag import BagError, BagWriter, message_definition, read_bag
from ev_common.cdr import (
    NS_PER_S,
    Float64MultiArrayEncoder,
    JointStateEncoder,
    clock_layout,
    encode_clock,
    joint_state_layout,
    multi_array_layout,
)
from ev_common.topics import Topic

TOPICS = (Topic('/clock', 'rosgraph_msgs/msg/Clock', '', '', '', '', '', 'tick_state'),
          Topic('/w', 'sensor_msgs/msg/JointState', '', '', '', '', '', 'tick_state'),
          Topic('/s', 'std_msgs/msg/Float64MultiArray', '', '', '', '', '', 'tick_state'))
NAMES = ('fl', 'fr', 'rl', 'rr')


def test_joint_state_definition_carries_its_dependencies():
    text = message_definition('sensor_msgs/msg/JointState')
    blocks = text.split('\n' + '=' * 80 + '\n')
    assert 'float64[] effort' in blocks[0]
    assert [b.splitlines()[0] for b in blocks[1:]] == ['MSG: std_msgs/Header',
                                                       'MSG: builtin_interfaces/Time']
    ma = message_definition('std_msgs/msg/Float64MultiArray')
    assert 'MSG: std_msgs/MultiArrayLayout' in ma and 'MSG: std_msgs/MultiArrayDimension' in ma


def _write_both_ways(tmp_path, n=300, chunk=4096):
    """The same messages written one by one and as tick frames (small chunks: many of them)."""
    rng = np.random.default_rng(1)
    data = [(rng.normal(size=4).tolist(), rng.normal(size=4).tolist(),
             rng.normal(size=(3, 5))) for _ in range(n)]
    w_enc = JointStateEncoder(NAMES, '', 0, 4, 4)
    s_enc = Float64MultiArrayEncoder('period', 'a,b,c,d,e', 5)
    # the same file name in two folders: a bag names its own file in its rosbag2 record
    (tmp_path / 'one').mkdir()
    (tmp_path / 'framed').mkdir()
    one = tmp_path / 'one' / 'run.mcap'
    with BagWriter(one, TOPICS, {'rig.test': {'yaml': 'a: 1'}}, chunk_size=chunk) as bag:
        for k, (v, e, s) in enumerate(data):
            t = k * 1_000_000
            bag.write('/clock', t, encode_clock(t))
            bag.write('/w', t, w_enc.encode(t, (), v, e))
            bag.write('/s', t, s_enc.encode(s))
    framed = tmp_path / 'framed' / 'run.mcap'
    with BagWriter(framed, TOPICS, {'rig.test': {'yaml': 'a: 1'}}, chunk_size=chunk) as bag:
        frame = bag.frame([('/clock', clock_layout(), 0),
                           ('/w', joint_state_layout(NAMES, '', 0, 4, 4), 0),
                           ('/s', multi_array_layout('period', 'a,b,c,d,e', 3, 5), 0)],
                          tail=True)
        for k, (v, e, s) in enumerate(data):
            t = k * 1_000_000
            st = divmod(t, NS_PER_S)
            frame.write(frame.pack(k + 1, (t, t), st, k + 1, (t, t), st, v, e, k + 1, (t, t),
                                   s), (t,))
    return one, framed, data


def test_frames_write_the_same_bytes(tmp_path):
    one, framed, _data = _write_both_ways(tmp_path)
    assert one.read_bytes() == framed.read_bytes()


def test_blocks_of_frames_write_the_same_bytes(tmp_path):
    """Frames written a block at a time (``pack_block`` + ``write_block``: the composed
    runner's vehicle period) give the bytes of writing them frame by frame (the tick-by-tick
    runner), with blocks of 1 to 13 frames, two time slots, a single message between blocks,
    and chunks (4 kB) that fill up inside a block: the chunk must still close after the frame
    that fills it."""
    rng = np.random.default_rng(2)
    sizes = rng.integers(1, 14, size=60)
    s_enc = Float64MultiArrayEncoder('period', 'a,b', 2)
    values = rng.normal(size=(int(sizes.sum()), 8))
    paths = []
    for way in ('frames', 'blocks'):
        (tmp_path / way).mkdir()
        paths.append(tmp_path / way / 'run.mcap')
        with BagWriter(paths[-1], TOPICS, chunk_size=4096) as bag:
            frame = bag.frame([('/clock', clock_layout(), 0),
                               ('/w', joint_state_layout(NAMES, '', 0, 4, 4), 1)])
            k = 0
            for n in sizes.tolist():
                ks = np.arange(k, k + n, dtype=np.int64)
                t_a, t_b = ks * 1_000_000, ks * 1_000_000 + 500_000
                if way == 'frames':
                    for i in range(n):
                        a, b = int(t_a[i]), int(t_b[i])
                        frame.write(frame.pack(k + i + 1, (a, a), divmod(a, NS_PER_S),
                                               k + i + 1, (b, b), divmod(b, NS_PER_S),
                                               values[k + i, :4].tolist(),
                                               values[k + i, 4:].tolist()), (a, b))
                else:
                    data = frame.pack_block(ks + 1, np.stack((t_a, t_a), axis=1),
                                            np.stack(np.divmod(t_a, NS_PER_S), axis=1),
                                            ks + 1, np.stack((t_b, t_b), axis=1),
                                            np.stack(np.divmod(t_b, NS_PER_S), axis=1),
                                            values[k:k + n, :4], values[k:k + n, 4:])
                    frame.write_block(data, np.stack((t_a, t_b), axis=1))
                k += n
                bag.write('/s', int(t_b[-1]), s_enc.encode(values[k - 1:k + 1, :2]))
    frames, blocks = (p.read_bytes() for p in paths)
    assert frames == blocks
    with paths[1].open('rb') as f:
        summary = make_reader(f).get_summary()
        assert summary.statistics.chunk_count > 20
        assert summary.statistics.message_count == 2 * len(values) + len(sizes)


def test_a_scratch_bag_holds_the_same_messages_without_crcs_and_message_indexes(tmp_path):
    """A scratch bag (a sweep's run that keeps none) holds the normal bag's messages, record
    for record: read back chunk by chunk (the analysis's reader) and by the mcap package, which
    checks a chunk's CRC unless it is 0 (MCAP's "not computed"). It has neither CRCs nor
    message index records, which MCAP makes optional."""
    from mcap.records import Chunk, MessageIndex
    from mcap.stream_reader import StreamReader

    from ev_common.bag import iter_topic_blocks
    rng = np.random.default_rng(4)
    values = rng.normal(size=(400, 8))
    w_enc = JointStateEncoder(NAMES, '', 0, 4, 4)
    paths = {}
    for scratch in (False, True):
        (tmp_path / str(scratch)).mkdir()
        paths[scratch] = tmp_path / str(scratch) / 'run.mcap'
        with BagWriter(paths[scratch], TOPICS, chunk_size=4096, compression='none',
                       scratch=scratch) as bag:
            for k, v in enumerate(values):
                t = k * 1_000_000
                bag.write('/clock', t, encode_clock(t))
                bag.write('/w', t, w_enc.encode(t, (), v[:4].tolist(), v[4:].tolist()))
    blocks = {s: [(topic, times.tolist(), np.asarray(block).tobytes())
                  for topic, times, block in iter_topic_blocks(p, ('/clock', '/w'))]
              for s, p in paths.items()}
    assert blocks[True] == blocks[False] and len(blocks[True]) > 10
    kinds = {}
    for s, p in paths.items():
        with p.open('rb') as f:
            records = list(StreamReader(f, skip_magic=False, emit_chunks=True).records)
        kinds[s] = ([r.uncompressed_crc for r in records if isinstance(r, Chunk)],
                    sum(isinstance(r, MessageIndex) for r in records))
        with p.open('rb') as f:
            got = [(c.topic, m.log_time, m.data)
                   for _s, c, m in make_reader(f, validate_crcs=True).iter_messages()]
        assert len(got) == 2 * len(values)
        kinds[s] += (got,)
    crcs, n_index, got = kinds[True]
    assert set(crcs) == {0} and n_index == 0
    assert 0 not in kinds[False][0] and kinds[False][1] > 0    # the normal bag has both
    assert got == kinds[False][2]
    with pytest.raises(BagError, match='lean writer'):
        BagWriter(tmp_path / 'x.mcap', TOPICS, writer='mcap', scratch=True)


def test_three_readers_decode_every_message(tmp_path):
    path, _framed, data = _write_both_ways(tmp_path)
    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == 3 * len(data)
        assert summary.statistics.chunk_count > 5
        got = {'/clock': 0, '/w': 0, '/s': 0}
        for _schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            k = got[channel.topic]
            if channel.topic == '/w':
                assert list(msg.velocity) == data[k][0] and list(msg.effort) == data[k][1]
                assert msg.header.stamp.nanosec == (k * 1_000_000) % NS_PER_S
            elif channel.topic == '/s':
                assert np.array_equal(np.array(msg.data).reshape(3, 5), data[k][2])
            got[channel.topic] += 1
        assert got == {'/clock': len(data), '/w': len(data), '/s': len(data)}
        assert {m.name for m in reader.iter_metadata()} == {'rig.test', 'rosbag2'}
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        n = 0
        for connection, _t, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            if connection.topic == '/w':
                assert msg.name == list(NAMES)
            n += 1
        assert n == 3 * len(data)


def test_interrupted_writer_leaves_a_complete_bag_and_no_partial(tmp_path):
    path = tmp_path / 'x.mcap'
    enc = JointStateEncoder(NAMES, '', 0, 4, 4)
    with pytest.raises(KeyboardInterrupt):
        with BagWriter(path, TOPICS) as bag:
            for k in range(100):
                bag.write('/w', k, enc.encode(k, (), [0.0] * 4, [0.0] * 4))
            raise KeyboardInterrupt
    assert not (tmp_path / 'x.mcap.partial').exists()
    assert len(read_bag(path).topic('/w')) == 100


def test_missing_bag_says_so(tmp_path):
    (tmp_path / 'y.mcap.partial').write_bytes(b'')
    with pytest.raises(BagError, match='did not finish'):
        read_bag(tmp_path / 'y.mcap')


def test_both_writers_write_the_same_bag(tmp_path):
    """The lean writer and the mcap package's (the recorder's): the same messages, metadata
    (the rosbag2 record included), channel metadata and statistics, as every reader sees them."""
    from mcap.reader import make_reader

    from ev_common.bag import read_bag
    rng = np.random.default_rng(2)
    enc = JointStateEncoder(NAMES, '', 0, 4, 4)
    s_enc = Float64MultiArrayEncoder('period', 'a,b,c,d,e', 5)
    paths = []
    for writer in ('lean', 'mcap'):
        (tmp_path / writer).mkdir()
        path = tmp_path / writer / 'run.mcap'
        with BagWriter(path, TOPICS, {'rig.test': {'yaml': 'a: 1'}}, chunk_size=4096,
                       writer=writer) as bag:
            for k in range(500):
                t = k * 1_000_000
                bag.write('/w', t, enc.encode(t, (), [float(k)] * 4, list(rng.normal(size=4))))
                bag.write('/clock', t, encode_clock(t))
                # every channel, the last one included (the writers number them differently)
                bag.write('/s', t, s_enc.encode(rng.normal(size=(2, 5))))
        paths.append(path)
        rng = np.random.default_rng(2)
    a, b = (read_bag(p) for p in paths)
    assert a.messages == b.messages and a.metadata == b.metadata and a.types == b.types

    def summary(p):
        with p.open('rb') as f:
            s = make_reader(f).get_summary()
        return ({c.topic: dict(c.metadata) for c in s.channels.values()},
                s.statistics.message_count, s.statistics.message_start_time,
                s.statistics.message_end_time)
    assert summary(paths[0]) == summary(paths[1])
    with pytest.raises(BagError, match='tick frames need the lean writer'):
        with BagWriter(tmp_path / 'f.mcap', TOPICS, writer='mcap') as bag:
            bag.frame([('/clock', clock_layout(), 0)]).write(b'', (0,))

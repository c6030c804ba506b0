"""The rig's CDR encoders against the ROS 2 serializer (rclpy, Fast CDR): each side decodes
the other's bytes to the same fields. (Byte equality is not the test: Fast CDR leaves its
alignment padding undefined; ours is zero, so recorded data is reproducible.)"""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt8MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ev_common.cdr import (
    NS_PER_S,
    Float64MultiArrayEncoder,
    JointStateEncoder,
    JointTrajectoryEncoder,
    compile_packer,
    decode_clock,
    decode_float64_multi_array,
    decode_joint_state,
    decode_joint_states,
    decode_joint_trajectories,
    decode_joint_trajectory,
    decode_relay,
    encode_clock,
    encode_relay,
    joint_state_layout,
)

T_NS = 12 * NS_PER_S + 345_678_901


@pytest.mark.parametrize('names,frame,lengths', [
    (('fl', 'fr', 'rl', 'rr'), '', (0, 4, 4)),
    (('speed_reference_m_per_s', 'steering_angle_rad', 'x'), 'dtc', (3, 0, 0)),
    (('a',), 'odd', (1, 1, 1)),
    ((), '', (0, 0, 0)),
])
def test_joint_state_round_trips_with_rclpy(names, frame, lengths):
    rng = np.random.default_rng(7)
    arrays = [rng.normal(size=n).tolist() for n in lengths]
    ours = JointStateEncoder(names, frame, *lengths).encode(T_NS, *arrays)
    msg = deserialize_message(ours, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    assert msg.header.frame_id == frame and list(msg.name) == list(names)
    for got, want in zip((msg.position, msg.velocity, msg.effort), arrays):
        assert list(got) == want
    ref = JointState()
    ref.header.stamp.sec, ref.header.stamp.nanosec = 12, 345_678_901
    ref.header.frame_id = frame
    ref.name = list(names)
    ref.position, ref.velocity, ref.effort = arrays
    theirs = serialize_message(ref)     # may carry trailing slack bytes: not compared
    t, f, n, p, v, e = decode_joint_state(theirs)
    assert (t, f, n) == (T_NS, frame, list(names))
    assert [p.tolist(), v.tolist(), e.tolist()] == arrays


@pytest.mark.parametrize('names', [('fl', 'fr', 'rl', 'rr'), ('a',), ('left_wheel', 'x')])
def test_joint_trajectory_round_trips_with_rclpy(names):
    rng = np.random.default_rng(11)
    vel, acc = (rng.normal(size=len(names)).tolist() for _ in range(2))
    ours = JointTrajectoryEncoder(names).encode(T_NS, vel, acc)
    msg = deserialize_message(ours, JointTrajectory)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345_678_901)
    assert msg.header.frame_id == '' and list(msg.joint_names) == list(names)
    assert len(msg.points) == 1
    pt = msg.points[0]
    assert list(pt.positions) == [] and list(pt.effort) == []
    assert list(pt.velocities) == vel and list(pt.accelerations) == acc
    assert (pt.time_from_start.sec, pt.time_from_start.nanosec) == (0, 0)
    # theirs, with two points and every array, through the general decoder
    ref = JointTrajectory()
    ref.header.stamp.sec, ref.header.stamp.nanosec = 12, 345_678_901
    ref.header.frame_id = 'odom'
    ref.joint_names = list(names)
    ref.points = [JointTrajectoryPoint(positions=vel, velocities=acc, accelerations=vel,
                                       effort=acc),
                  JointTrajectoryPoint(velocities=vel)]
    ref.points[1].time_from_start.sec, ref.points[1].time_from_start.nanosec = 2, 5
    t, frame, got_names, points = decode_joint_trajectory(serialize_message(ref))
    assert (t, frame, got_names) == (T_NS, 'odom', list(names))
    assert [[a.tolist() for a in p[:4]] for p in points] == [[vel, acc, vel, acc],
                                                             [[], vel, [], []]]
    assert [p[4] for p in points] == [0, 2 * NS_PER_S + 5]


def test_joint_trajectories_decode_in_one_pass_as_one_by_one():
    enc = JointTrajectoryEncoder(('fl', 'fr', 'rl', 'rr'))
    rng = np.random.default_rng(5)
    vel, acc = rng.normal(size=(30, 4)), rng.normal(size=(30, 4))
    msgs = [enc.encode(T_NS + k * 10_000_000, vel[k], acc[k]) for k in range(30)]
    block = np.frombuffer(b''.join(msgs), dtype=np.uint8).reshape(30, -1)
    t, names, v, a = decode_joint_trajectories(block)
    assert names == ['fl', 'fr', 'rl', 'rr']
    assert t.tolist() == [T_NS + k * 10_000_000 for k in range(30)]
    assert np.array_equal(v, vel) and np.array_equal(a, acc)
    one = [decode_joint_trajectory(m) for m in msgs]
    assert np.array_equal(np.array([p[3][0][1] for p in one]), vel)


def test_multi_array_round_trips_with_rclpy():
    a = np.random.default_rng(3).normal(size=(20, 36))
    ours = Float64MultiArrayEncoder('period', 'x,y', 36).encode(a)
    msg = deserialize_message(ours, Float64MultiArray)
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('period', 20, 720),
                                                                     ('x,y', 36, 36)]
    assert np.array_equal(np.array(msg.data).reshape(20, 36), a)
    ref = Float64MultiArray()
    ref.layout.dim = [MultiArrayDimension(label='period', size=20, stride=720),
                      MultiArrayDimension(label='x,y', size=36, stride=36)]
    ref.data = a.ravel().tolist()
    dims, back = decode_float64_multi_array(serialize_message(ref))
    assert dims == [('period', 20, 720), ('x,y', 36, 36)] and np.array_equal(back, a)


@pytest.mark.parametrize('lengths', [(), (0,), (1, 7, 250), (3, 1, 2, 58_000)])
def test_relay_round_trips_with_rclpy(lengths):
    """/plant/exchange: rclpy reads our relay as a UInt8MultiArray whose dims give each
    message's topic, length and offset and whose data is the messages one after the other;
    a relay rclpy serializes reads back as the same messages (topic names of odd lengths
    exercise the labels' padding)."""
    rng = np.random.default_rng(5)
    frames = [(f'/t{"x" * k}', rng.integers(0, 256, n, dtype=np.uint8).tobytes())
              for k, n in enumerate(lengths)]
    msg = deserialize_message(encode_relay(frames), UInt8MultiArray)
    offsets = np.cumsum([0, *lengths])[:-1].tolist()
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [
        (topic, len(data), off) for (topic, data), off in zip(frames, offsets)]
    assert bytes(msg.data) == b''.join(data for _t, data in frames)
    ref = UInt8MultiArray()
    ref.layout.dim = [MultiArrayDimension(label=t, size=len(d), stride=o)
                      for (t, d), o in zip(frames, offsets)]
    ref.data = b''.join(data for _t, data in frames)
    assert decode_relay(serialize_message(ref)) == frames


def test_a_torn_relay_is_refused_naming_it():
    """A relay cut short, or whose dims do not tile its data, is a ValueError that says so
    (the recorder turns it into a named fault rather than writing wrong messages)."""
    good = encode_relay([('/a', b'12345'), ('/b', b'678')])
    with pytest.raises(ValueError, match='data bytes'):
        decode_relay(good[:-1])
    with pytest.raises(ValueError, match='cut short in its layout'):
        decode_relay(good[:10])
    ref = UInt8MultiArray()
    ref.layout.dim = [MultiArrayDimension(label='/a', size=5, stride=1)]
    ref.data = b'12345'
    with pytest.raises(ValueError, match='/a at bytes 1..6'):
        decode_relay(serialize_message(ref))


def test_clock_round_trips_with_rclpy():
    assert deserialize_message(encode_clock(T_NS), Clock).clock.nanosec == 345_678_901
    c = Clock()
    c.clock.sec, c.clock.nanosec = 12, 345_678_901
    assert decode_clock(serialize_message(c)) == T_NS
    assert serialize_message(c) == encode_clock(T_NS)      # no padding in Clock


def test_packed_frame_is_the_concatenation_of_single_messages():
    """compile_packer over several layouts gives exactly the bytes of each encoder in turn."""
    names = ('fl', 'fr', 'rl', 'rr')
    e1 = JointStateEncoder(names, '', 0, 4, 4)
    e2 = JointStateEncoder(('a', 'bcd'), 'dtc', 2, 0, 0)
    pack = compile_packer([joint_state_layout(names, '', 0, 4, 4),
                           joint_state_layout(('a', 'bcd'), 'dtc', 2, 0, 0)])
    v, t, p = [1.0, 2, 3, 4], [5.0, 6, 7, 8], [9.0, 10.0]
    assert pack(divmod(T_NS, NS_PER_S), v, t, divmod(T_NS, NS_PER_S), p) == \
        e1.encode(T_NS, (), v, t) + e2.encode(T_NS, p)


def test_batch_decoding_equals_one_by_one():
    enc = JointStateEncoder(('a', 'b'), 'x', 2, 0, 2)
    datas = [enc.encode(k * 1000, [k, -k], (), [2.0 * k, 3.5]) for k in range(50)]
    t, f, n, p, v, e = decode_joint_states(datas)
    for k, d in enumerate(datas):
        tk, fk, nk, pk, vk, ek = decode_joint_state(d)
        assert t[k] == tk and f == fk and n == nk
        assert np.array_equal(p[k], pk) and np.array_equal(e[k], ek) and v.shape == (50, 0)

"""The rig's bags carry what rosbag2 (Jazzy) writes, read back the way its MCAP storage plugin
reads it.

Sources followed (ros2/rosbag2): ``rosbag2_storage_mcap/src/mcap_storage.cpp``
(``MCAPStorage::get_metadata``: each channel's ``offered_qos_profiles`` and ``topic_type_hash``
metadata, the ``ROS_DISTRO`` key of the metadata record named ``rosbag2``, message counts and
times from the MCAP statistics), ``rosbag2_storage/src/rosbag2_storage/qos.cpp``
(``convert<Rosbag2QoS>::decode``: the profile's keys; from metadata version 9 the policies by
rmw's names; durations as ``sec``/``nsec``) and ``rosbag2_storage/include/rosbag2_storage/
yaml.hpp`` (``convert<BagMetadata>::decode``: the keys of the serialized bag metadata).

The independent references are the rmw itself (the QoS and type hash that Fast DDS reports for
a live publisher of the rig's) and the MCAP file's own summary (statistics record).
"""
import time

import pytest
import yaml
from mcap.reader import make_reader

from ev_common import rosbag2
from ev_common.topics import ROS_DISTRO, TOPICS
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve

#: The keys convert<Rosbag2QoS>::decode reads (each must be there: it indexes them).
QOS_KEYS = {'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions'}
#: The keys convert<BagMetadata>::decode reads at version 9.
METADATA_KEYS = {'version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                 'topics_with_message_count', 'relative_file_paths', 'compression_format',
                 'compression_mode', 'files', 'custom_data', 'ros_distro'}


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('rosbag2') / 'run.mcap'
    return run(resolve(Scenario(duration_s=0.02)), path, progress=False).bag_path


@pytest.fixture(scope='module')
def summary(bag):
    with bag.open('rb') as f:
        reader = make_reader(f)
        s = reader.get_summary()
        records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return s, records


@pytest.fixture(scope='module')
def offered():
    """What rmw reports for a live publisher of the rig's QoS, one per message type:
    (QoS profile, type hash) by type name."""
    import rclpy

    from ev_common.ros import PUBLISH_QOS, message_class
    types = sorted({t.type for t in TOPICS})
    rclpy.init()
    node = rclpy.create_node('rosbag2_reference')
    out = {}
    try:
        for i, t in enumerate(types):
            node.create_publisher(message_class(t), f'/rosbag2_reference_{i}', PUBLISH_QOS)
        deadline = time.monotonic() + 10
        while len(out) < len(types) and time.monotonic() < deadline:
            for i in range(len(types)):
                for info in node.get_publishers_info_by_topic(f'/rosbag2_reference_{i}'):
                    out[info.topic_type] = (info.qos_profile, str(info.topic_type_hash))
            time.sleep(0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    assert set(out) == set(types), out
    return out


def _duration_ns(d: dict) -> int:
    return d['sec'] * 1_000_000_000 + d['nsec']


def test_every_channel_offers_the_publishers_qos(summary, offered):
    """offered_qos_profiles of every channel is a YAML list with one profile that the plugin's
    decoder takes (every key, rmw's policy names) and that is the QoS a live publisher of the
    rig offers, as rmw reports it: reliable, transient local, automatic liveliness, infinite
    deadline, lifespan and lease; history and depth (which rmw does not report for an
    endpoint) are the rig's publisher profile's."""
    from ev_common.ros import PUBLISH_QOS
    s, _records = summary
    channels = {c.topic: c for c in s.channels.values()}
    assert set(channels) == {t.name for t in TOPICS}
    names = {1: 'reliable', 2: 'best_effort'}, {1: 'transient_local', 2: 'volatile'}, \
        {1: 'automatic', 3: 'manual_by_topic'}
    for topic, channel in channels.items():
        profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert isinstance(profiles, list) and len(profiles) == 1, topic
        p = profiles[0]
        assert set(p) == QOS_KEYS, topic
        qos, _hash = offered[s.schemas[channel.schema_id].name]
        assert p['reliability'] == names[0][int(qos.reliability)]
        assert p['durability'] == names[1][int(qos.durability)]
        assert p['liveliness'] == names[2][int(qos.liveliness)]
        for key, reported in (('deadline', qos.deadline), ('lifespan', qos.lifespan),
                              ('liveliness_lease_duration', qos.liveliness_lease_duration)):
            assert _duration_ns(p[key]) == reported.nanoseconds, (topic, key)
        assert p['history'] == 'keep_last' and int(PUBLISH_QOS.history) == 1
        assert p['depth'] == PUBLISH_QOS.depth
        assert p['avoid_ros_namespace_conventions'] is False


def test_every_channel_carries_the_type_hash_rmw_reports(summary, offered):
    s, _records = summary
    for channel in s.channels.values():
        type_name = s.schemas[channel.schema_id].name
        assert channel.metadata['topic_type_hash'] == offered[type_name][1], channel.topic
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')


def test_the_rosbag2_record_describes_the_bag(bag, summary):
    """The ``rosbag2`` record: ROS_DISTRO, and serialized bag metadata with every key the
    plugin decodes, whose counts and times are the MCAP statistics' and whose topics are the
    channels with the same QoS and hash."""
    s, records = summary
    record = records[rosbag2.RECORD_NAME]
    assert record['ROS_DISTRO'] == ROS_DISTRO == 'jazzy'
    info = yaml.safe_load(record['serialized_metadata'])
    assert set(info) == METADATA_KEYS
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy' and info['relative_file_paths'] == [bag.name]
    st = s.statistics
    assert info['message_count'] == st.message_count
    assert info['starting_time']['nanoseconds_since_epoch'] == st.message_start_time
    assert info['duration']['nanoseconds'] == st.message_end_time - st.message_start_time
    by_topic = {c.topic: (cid, c) for cid, c in s.channels.items()}
    assert [t['topic_metadata']['name'] for t in info['topics_with_message_count']] == \
        [t.name for t in TOPICS]
    for entry in info['topics_with_message_count']:
        meta = entry['topic_metadata']
        cid, channel = by_topic[meta['name']]
        assert entry['message_count'] == st.channel_message_counts.get(cid, 0), meta['name']
        assert meta['type'] == s.schemas[channel.schema_id].name
        assert meta['serialization_format'] == 'cdr'
        assert meta['offered_qos_profiles'] == channel.metadata['offered_qos_profiles']
        assert meta['type_description_hash'] == channel.metadata['topic_type_hash']
    assert info['files'] == [{'path': bag.name, 'starting_time': info['starting_time'],
                              'duration': info['duration'],
                              'message_count': info['message_count']}]

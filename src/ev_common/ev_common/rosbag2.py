"""What rosbag2 (Jazzy) writes into an MCAP file besides the messages, so that ``ros2 bag``
takes the rig's bags whole: each channel's ``offered_qos_profiles`` and ``topic_type_hash``, and
a ``rosbag2`` metadata record with the ROS distribution and the serialized bag metadata.

Followed, from the rosbag2 sources (ros2/rosbag2):

- rosbag2_storage_mcap/src/mcap_storage.cpp: ``create_topic`` puts ``offered_qos_profiles`` and
  ``topic_type_hash`` into each channel's metadata; ``get_metadata`` reads them back, and the
  ROS distribution from the ``ROS_DISTRO`` key of the metadata record named ``rosbag2``;
- rosbag2_storage/src/rosbag2_storage/qos.cpp: a QoS profile is a YAML mapping (history, depth,
  reliability, durability, deadline, lifespan, liveliness, liveliness_lease_duration,
  avoid_ros_namespace_conventions); from metadata version 9 the policies are rmw's names
  (``keep_last``, ``reliable``, ``transient_local``, ``automatic``) and durations
  ``{sec, nsec}``; ``offered_qos_profiles`` is a YAML list of the publishers' profiles;
- rosbag2_storage/include/rosbag2_storage/yaml.hpp: the bag metadata's layout (version,
  storage_identifier, duration, starting_time, message_count, topics_with_message_count,
  compression, relative_file_paths, files, custom_data, ros_distro).

The type hashes (RIHS01, REP 2011) are those the interfaces' packages install with their
definitions (``share/<pkg>/msg/<Type>.json``), the ones rmw reports for a live publisher.
"""
from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Iterable, Mapping

import yaml

from ev_common.topics import PUBLISHER_QOS, ROS_DISTRO, OfferedQos, Topic

#: The name of the metadata record, and the bag metadata version rosbag2 (Jazzy) writes.
RECORD_NAME = 'rosbag2'
METADATA_VERSION = 9
#: rmw's infinite duration (RMW_DURATION_INFINITE), what Fast DDS reports for the default
#: deadline, lifespan and liveliness lease.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


def type_hash(type_name: str, share_dirs: Iterable[Path]) -> str:
    """The RIHS01 hash of ``pkg/msg/Type``, from its installed type description (read once
    per process: every bag asks for it twice, at its channels and in its rosbag2 record)."""
    return _type_hash(type_name, tuple(share_dirs))


@functools.lru_cache(maxsize=None)
def _type_hash(type_name: str, share_dirs: tuple[Path, ...]) -> str:
    pkg, _, name = type_name.partition('/msg/')
    for share in share_dirs:
        path = share / pkg / 'msg' / f'{name}.json'
        if path.is_file():
            for entry in json.loads(path.read_text()).get('type_hashes', []):
                if entry.get('type_name') == type_name:
                    return entry['hash_string']
    raise FileNotFoundError(f'no type description {pkg}/msg/{name}.json (with its hash) under '
                            f'{", ".join(map(str, share_dirs))}')


def qos_profile(qos: OfferedQos) -> dict:
    """One offered QoS profile as rosbag2 serializes it (metadata version 9)."""
    return {'history': qos.history, 'depth': qos.depth, 'reliability': qos.reliability,
            'durability': qos.durability, 'deadline': dict(INFINITE_DURATION),
            'lifespan': dict(INFINITE_DURATION), 'liveliness': qos.liveliness,
            'liveliness_lease_duration': dict(INFINITE_DURATION),
            'avoid_ros_namespace_conventions': False}


@functools.lru_cache(maxsize=None)
def offered_qos_profiles(qos: OfferedQos = PUBLISHER_QOS) -> str:
    """A channel's ``offered_qos_profiles``: the YAML list of its publishers' profiles (one:
    every topic of the rig has one publisher). Kept per profile: a bag asks for it twice per
    topic, and PyYAML's emitter takes ~1.5 ms each time."""
    return yaml.safe_dump([qos_profile(qos)], sort_keys=False)


def channel_metadata(topic: Topic, share_dirs: Iterable[Path]) -> dict[str, str]:
    """The metadata of ``topic``'s channel, as rosbag2 writes it."""
    return {'offered_qos_profiles': offered_qos_profiles(),
            'topic_type_hash': type_hash(topic.type, share_dirs)}


def metadata_record(file_name: str, topics: Iterable[Topic], counts: Mapping[str, int],
                    share_dirs: Iterable[Path], t_min_ns: int, t_max_ns: int
                    ) -> dict[str, str]:
    """The ``rosbag2`` metadata record of a finished bag: ``ROS_DISTRO`` and
    ``serialized_metadata`` (the bag's metadata as ``ros2 bag info`` shows it; ``counts``: the
    messages per topic, ``t_min_ns`` / ``t_max_ns`` the first and last log time)."""
    topics = list(topics)
    duration = {'nanoseconds': max(0, t_max_ns - t_min_ns)}
    start = {'nanoseconds_since_epoch': t_min_ns}
    total = sum(counts.get(t.name, 0) for t in topics)
    info = {
        'version': METADATA_VERSION, 'storage_identifier': 'mcap', 'duration': duration,
        'starting_time': start, 'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type, 'serialization_format': 'cdr',
                                'offered_qos_profiles': offered_qos_profiles(),
                                'type_description_hash': type_hash(t.type, share_dirs)},
             'message_count': counts.get(t.name, 0)} for t in topics],
        # MCAP compresses by chunk, not by message or file: rosbag2's fields stay empty
        'compression_format': '', 'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': start, 'duration': duration,
                   'message_count': total}],
        'custom_data': {}, 'ros_distro': ROS_DISTRO}
    # the BagMetadata mapping itself (as mcap_storage.cpp serializes it), not wrapped in
    # metadata.yaml's rosbag2_bagfile_information
    return {'ROS_DISTRO': ROS_DISTRO, 'serialized_metadata': yaml.safe_dump(info, sort_keys=False)}

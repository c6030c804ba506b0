"""ev_common.ros.WaitLoop runs on rclpy internals that are not public API (the C extension's
WaitSet, a subscription's handle), kept because they cost less than the public executors
(benchmarks/wait_loop_benchmark.py; docs/graph.md). This test fails loudly, naming what
changed, if a new rclpy moves them, before any node hangs or crashes on it."""
import inspect

import pytest


def test_the_private_rclpy_api_the_wait_loop_uses_is_there():
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    assert hasattr(_rclpy, 'WaitSet'), 'rclpy_implementation.WaitSet is gone'
    for method in ('clear_entities', 'add_subscription', 'wait', 'get_ready_entities'):
        assert hasattr(_rclpy.WaitSet, method), f'rclpy WaitSet.{method} is gone'
    from rclpy.subscription import Subscription
    assert 'handle' in dict(inspect.getmembers(Subscription)), 'Subscription.handle is gone'
    assert hasattr(_rclpy.Subscription, 'take_message'), \
        'rclpy_implementation.Subscription.take_message is gone'
    assert hasattr(_rclpy.Subscription, 'pointer'), \
        'rclpy_implementation.Subscription.pointer is gone'


def test_a_wait_loop_takes_a_message_end_to_end():
    """One raw message through a publisher and a WaitLoop in this process: the private calls
    work together as the nodes use them (waited, ready, taken, handed to the callback)."""
    import time

    import rclpy
    from sensor_msgs.msg import JointState

    from ev_common.cdr import JointStateEncoder
    from ev_common.ros import LOOP_QOS, WaitLoop
    from ev_common.topics import PLANT_STATE_CHANNELS
    rclpy.init()
    try:
        node = rclpy.create_node('wait_loop_api_test')
        pub = node.create_publisher(JointState, '/wait_loop_api_test', LOOP_QOS)
        got = []
        node.create_subscription(JointState, '/wait_loop_api_test', got.append, LOOP_QOS,
                                 raw=True)
        loop = WaitLoop(node)
        enc = JointStateEncoder(PLANT_STATE_CHANNELS, n_position=len(PLANT_STATE_CHANNELS))
        data = enc.encode(7, [1.0] * len(PLANT_STATE_CHANNELS))
        deadline = time.monotonic() + 20
        while not got and time.monotonic() < deadline:
            pub.publish(data)
            loop.spin_once(0.05)
        assert got and bytes(got[0]) == data
        node.destroy_node()
    finally:
        rclpy.shutdown()


def test_a_wait_loop_refuses_non_raw_subscriptions():
    import rclpy
    from sensor_msgs.msg import JointState

    from ev_common.ros import LOOP_QOS, WaitLoop
    rclpy.init()
    try:
        node = rclpy.create_node('wait_loop_api_test_typed')
        node.create_subscription(JointState, '/x', lambda _m: None, LOOP_QOS)
        with pytest.raises(ValueError, match='raw subscriptions only'):
            WaitLoop(node)
        node.destroy_node()
    finally:
        rclpy.shutdown()

"""Driver node: plays a route or drive cycle on simulated time.

On every /clock from the plant (stamp t_k) it publishes /driver/command stamped t_k: speed
reference, steering angle, grade and surface (ev_common.topics). A repeated stamp re-sends
the cached command. Parameters: ``route`` (ros2_ws/config/driver.yaml).
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ev_common import messages
from ev_common.cdr import decode_clock
from ev_common.config import ConfigError
from ev_common.ros import LOOP_QOS, PUBLISH_QOS, declare, run_node
from ev_common.topics import CLOCK_TOPIC, DRIVER_TOPIC
from ev_driver.driver import Driver
from ev_driver.profiles import load_profile


class DriverNode(Node):
    def __init__(self) -> None:
        super().__init__('driver')
        route = declare(self, 'route', 'paper_route',
                        'shipped route/cycle name or a .yaml route / .csv trace path')
        try:
            self.driver = Driver(load_profile(route))
        except ConfigError as exc:
            raise ConfigError(f'node driver: parameter route: {exc}') from None
        self._enc = messages.driver_encoder()
        self._pub = self.create_publisher(JointState, DRIVER_TOPIC, PUBLISH_QOS)
        self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, LOOP_QOS, raw=True)
        self._last = (None, b'')

    def _on_clock(self, data: bytes) -> None:
        t_ns = decode_clock(data)
        if t_ns != self._last[0]:
            self._last = (t_ns, self._enc.encode(t_ns, self.driver.command(t_ns * 1e-9)))
        self._pub.publish(self._last[1])


def main() -> None:
    sys.exit(run_node(DriverNode))


if __name__ == '__main__':
    main()

"""Driver node: plays a route or drive cycle on simulated time.

The driver runs at the vehicle period Tv. On every /clock from the plant (stamp t_j, one per
vehicle period) it publishes /driver/command stamped t_j + Tv: speed reference and its rate
over the period, steering angle, grade and surface (ev_common.topics), one period ahead. The
command depends on simulated time only, so previewing it takes the driver and the electronic
differential off the lockstep's critical path: when the plant starts period t_j, the
references for t_j are already at the controllers, and the plant waits for the controllers
alone. The first clock (t_0) is also answered with t_0's own command. A repeated stamp (the
plant re-sends a step whose inputs are missing) re-sends both cached commands. Parameters:
``route`` (ros2_ws/config/driver.yaml) and ``tv_s``, the vehicle period of plant.yaml's
``sim`` (passed by the launcher).
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ev_common import messages
from ev_common.cdr import decode_clock
from ev_common.config import DRIVER_FILE_NODES, ConfigError
from ev_common.ros import LOOP_QOS, RunEnd, declare, publisher, run_node
from ev_common.topics import CLOCK_TOPIC, DRIVER_TOPIC
from ev_driver.driver import Driver
from ev_driver.profiles import load_profile


class DriverNode(Node):
    def __init__(self) -> None:
        super().__init__('driver')
        route = declare(self, 'route', 'paper_route',
                        'shipped route/cycle name or a .yaml route / .csv trace path')
        tv_s = declare(self, 'tv_s', 0.01, 'vehicle period (s): the rate of the commands, the '
                       'span of their speed rate and the preview step')
        if not tv_s > 0.0:
            raise ConfigError(f'node driver: parameter tv_s must be > 0, got {tv_s!r}')
        try:
            self.driver = Driver(load_profile(route), tv_s)
        except ConfigError as exc:
            raise ConfigError(f'node driver: parameter route: {exc}') from None
        self.tv_ns = int(round(tv_s * 1e9))
        self._run_end = RunEnd(self, tv_s)
        self._enc = messages.driver_encoder()
        self._pub = publisher(self, JointState, DRIVER_TOPIC)
        self.create_subscription(Clock, CLOCK_TOPIC, self._on_clock, LOOP_QOS, raw=True)
        self._sent: dict[int, bytes] = {}

    def unfinished(self) -> str | None:
        return self._run_end.unfinished(max(self._sent, default=None))

    def _command(self, t_ns: int) -> bytes:
        return self._enc.encode(t_ns, self.driver.command(t_ns * 1e-9))

    def _on_clock(self, data: bytes) -> None:
        t_ns = decode_clock(data)
        ahead = t_ns + self.tv_ns
        if ahead in self._sent:             # a repeated step: send what it had again
            for t in (t_ns, ahead):
                if t in self._sent:
                    self._pub.publish(self._sent[t])
            return
        if not self._sent:                  # the first clock: t_0 has no preview yet
            self._sent[t_ns] = self._command(t_ns)
            self._pub.publish(self._sent[t_ns])
        self._sent[ahead] = self._command(ahead)
        self._pub.publish(self._sent[ahead])
        for old in [t for t in self._sent if t < t_ns]:
            del self._sent[old]


def main() -> None:
    sys.exit(run_node(DriverNode, params_for=DRIVER_FILE_NODES))


if __name__ == '__main__':
    main()

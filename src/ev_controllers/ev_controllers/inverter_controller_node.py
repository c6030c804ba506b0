"""Inverter controller node, started twice (``side`` = left or right).

When both the wheel speed reference and the plant's wheel speeds for a step (stamp t_k) are
in, it runs the speed loops of its two motors once and publishes /inverter/<side>/command
stamped t_k: the switching law's name (frame_id) and parameters, torque references first. In
tick mode the plant evaluates that law every Ts. A repeated step re-sends the cached command;
the loops never run twice for one step. Parameters: the ``inverter_controller`` section of
ros2_ws/config/controllers.yaml (key ``/**/inverter_controller``: the two nodes run in the
namespaces /left and /right), plus ``side``, ``tc_s`` and ``ts_s`` (the plant's tick and
switching period, passed by the launcher from plant.yaml).
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState

from ev_common import messages
from ev_common.cdr import decode_joint_state
from ev_common.config import ConfigError
from ev_common.ros import LOOP_QOS, PUBLISH_QOS, declare, load_node_params, run_node
from ev_common.topics import (
    DIFFERENTIAL_TOPIC,
    SIDE_WHEELS,
    SIDES,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
)
from ev_controllers.inverter_controller import InverterController, law_names
from ev_controllers.params import InverterControllerParams

_NODE_PARAMS = ('side', 'tc_s', 'ts_s')


class InverterControllerNode(Node):
    def __init__(self) -> None:
        super().__init__('inverter_controller',
                         automatically_declare_parameters_from_overrides=True)
        side = declare(self, 'side', 'left', 'which inverter: left (fl, rl) or right (fr, rr)')
        tc_s = declare(self, 'tc_s', 0.001, 'control tick of the plant (s)')
        ts_s = declare(self, 'ts_s', 5e-5, 'switching period of the plant (s)')
        if side not in SIDES:
            raise ConfigError(f'node {self.get_fully_qualified_name()}: parameter side must be '
                              f'one of {SIDES}, got {side!r}')
        params = load_node_params(self, InverterControllerParams, exclude=_NODE_PARAMS)
        self.core = InverterController(params, side, tc_s, ts_s)
        self.side = side
        name = params.torque_controller
        self._enc = messages.command_encoder(name, law_names(name)[0])
        self._i = tuple(WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
        self._i_ref = WHEEL_NAMES.index(SIDE_WHEELS[side][0])
        self._pub = self.create_publisher(JointState, command_topic(side), PUBLISH_QOS)
        self.create_subscription(JointState, DIFFERENTIAL_TOPIC, self._on_ref, LOOP_QOS,
                                 raw=True)
        self.create_subscription(JointState, WHEELS_TOPIC, self._on_wheels, LOOP_QOS, raw=True)
        self._refs: dict[int, float] = {}      # references may run a tick ahead
        self._wheels: tuple | None = None
        self._last = (None, b'')

    def _on_ref(self, data: bytes) -> None:
        t_ns, _f, _n, _p, vel, _e = decode_joint_state(data)
        self._refs[t_ns] = float(vel[self._i_ref])
        self._try_step()

    def _on_wheels(self, data: bytes) -> None:
        t_ns, _f, _n, _p, vel, _e = decode_joint_state(data)
        self._wheels = (t_ns, float(vel[self._i[0]]), float(vel[self._i[1]]))
        self._try_step()

    def _try_step(self) -> None:
        if self._wheels is None or self._wheels[0] not in self._refs:
            return
        t_ns = self._wheels[0]
        if t_ns != self._last[0]:
            if self._last[0] is not None and t_ns < self._last[0]:
                return              # an old step: its answer went out already
            params = self.core.tick(self._refs[t_ns], self._wheels[1],
                                    self._wheels[2]).tolist()
            self._last = (t_ns, self._enc.encode(t_ns, params))
            for old in [t for t in self._refs if t < t_ns]:
                del self._refs[old]
        self._pub.publish(self._last[1])


def main() -> None:
    sys.exit(run_node(InverterControllerNode))


if __name__ == '__main__':
    main()

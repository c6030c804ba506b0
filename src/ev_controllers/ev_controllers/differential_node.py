"""Electronic differential node (paper eqs 20-22).

On every /driver/command (stamp t_j, one per vehicle period Tv) it publishes
/differential/wheel_speed_reference stamped t_j: one reference per side, the same for the front
and rear wheel, with its rate over the period (a one-point JointTrajectory: velocities and
accelerations), which the inverter controllers follow as a ramp over the period's ticks.
Parameters: the ``differential`` section of ros2_ws/config/controllers.yaml.
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ev_common import messages
from ev_common.cdr import decode_joint_state
from ev_common.config import CONTROLLER_FILE_NODES
from ev_common.node_process import RUN_END_PARAM
from ev_common.ros import (
    LOOP_QOS,
    NodeFault,
    RunEnd,
    declare,
    load_node_params,
    publisher,
    run_node,
)
from ev_common.topics import DIFFERENTIAL_TOPIC, DRIVER_CHANNELS, DRIVER_TOPIC
from ev_controllers.differential import wheel_speed_references
from ev_controllers.params import DifferentialParams

_I_SPEED = DRIVER_CHANNELS.index('speed_reference_m_per_s')
_I_RATE = DRIVER_CHANNELS.index('speed_reference_rate_m_per_s2')
_I_STEER = DRIVER_CHANNELS.index('steering_angle_rad')


class DifferentialNode(Node):
    def __init__(self) -> None:
        super().__init__('differential', automatically_declare_parameters_from_overrides=True)
        self.params = load_node_params(self, DifferentialParams,
                                       exclude=(RUN_END_PARAM, 'tv_s'))
        self._run_end = RunEnd(self, declare(self, 'tv_s', 0.01, 'vehicle period (s): the '
                                             'rate of the driver\'s commands'))
        self._enc = messages.reference_encoder()
        self._pub = publisher(self, JointTrajectory, DIFFERENTIAL_TOPIC)
        self.create_subscription(JointState, DRIVER_TOPIC, self._on_command, LOOP_QOS, raw=True)
        self._last = (None, b'')

    def unfinished(self) -> str | None:
        return self._run_end.unfinished(self._last[0])

    def _on_command(self, data: bytes) -> None:
        t_ns, _frame, names, pos, _v, _e = decode_joint_state(data)
        if t_ns != self._last[0]:
            if tuple(names) != DRIVER_CHANNELS:
                raise NodeFault(f'differential: {DRIVER_TOPIC} has channels {names}, expected '
                                f'{list(DRIVER_CHANNELS)}')
            try:
                left, right = wheel_speed_references(pos[_I_SPEED], pos[_I_STEER], self.params)
                a_left, a_right = wheel_speed_references(pos[_I_RATE], pos[_I_STEER],
                                                         self.params)
            except ValueError as exc:
                raise NodeFault(f'differential: {exc} at t = {t_ns * 1e-9:.6f} s') from None
            self._last = (t_ns, self._enc.encode(t_ns, (left, right, left, right),
                                                 (a_left, a_right, a_left, a_right)))
        self._pub.publish(self._last[1])


def main() -> None:
    sys.exit(run_node(DifferentialNode, params_for=CONTROLLER_FILE_NODES))


if __name__ == '__main__':
    main()

"""Inverter controller node, started twice (``side`` = left or right).

When the plant's wheel speeds for a step (stamp t_k) and the wheel speed reference of its
vehicle period (stamp t_j = t_k - (t_k mod Tv): the differential runs at the vehicle period)
are in, it runs the speed loop of its two motors once on the reference at t_k (the period's
reference and rate, ev_common.speed_loop.reference_at) and publishes
/inverter/<side>/command stamped t_k: the switching law's name (frame_id) and parameters,
torque references first. In tick mode the plant evaluates that law every Ts. A repeated step
re-sends the cached command; the loop never runs twice for one step. Parameters: the
``inverter_controller`` section of ros2_ws/config/controllers.yaml (key
``/**/inverter_controller``: the two nodes run in the namespaces /left and /right), plus
``side``, ``tv_s``, ``tc_s`` and ``ts_s`` (the vehicle period, the tick and the switching
period of plant.yaml's ``sim``, passed by the launcher).
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ev_common import messages
from ev_common.cdr import JointStateDecoder, decode_joint_trajectory
from ev_common.config import CONTROLLER_FILE_NODES, ConfigError
from ev_common.node_process import RUN_END_PARAM
from ev_common.ros import (
    LOOP_QOS,
    RunEnd,
    declare,
    load_node_params,
    publisher,
    run_node,
)
from ev_common.speed_loop import reference_at
from ev_common.switching import N_MEAS
from ev_common.topics import (
    DIFFERENTIAL_TOPIC,
    SIDE_WHEELS,
    SIDES,
    WHEEL_NAMES,
    WHEELS_TOPIC,
    command_topic,
    law_state_topic,
    measurement_topic,
    switching_topic,
)
from ev_controllers.inverter_controller import InverterController, command_names, law_names
from ev_controllers.params import InverterControllerParams

_NODE_PARAMS = ('side', 'tv_s', 'tc_s', 'ts_s', 'exchange', RUN_END_PARAM)


class InverterControllerNode(Node):
    def __init__(self) -> None:
        super().__init__('inverter_controller',
                         automatically_declare_parameters_from_overrides=True)
        side = declare(self, 'side', 'left', 'which inverter: left (fl, rl) or right (fr, rr)')
        tv_s = declare(self, 'tv_s', 0.01, 'vehicle period (s): the references\' rate')
        tc_s = declare(self, 'tc_s', 0.001, 'control tick of the plant (s)')
        self._tv_ns = int(round(tv_s * 1e9))
        ts_s = declare(self, 'ts_s', 5e-5, 'switching period of the plant (s)')
        if side not in SIDES:
            raise ConfigError(f'node {self.get_fully_qualified_name()}: parameter side must be '
                              f'one of {SIDES}, got {side!r}')
        exchange = declare(self, 'exchange', 'tick',
                           'tick: send the law parameters each tick (the plant runs the law); '
                           'switching: run the law here on each period\'s measurement')
        if exchange not in ('tick', 'switching'):
            raise ConfigError(f'node {self.get_fully_qualified_name()}: parameter exchange '
                              f'must be tick or switching, got {exchange!r}')
        params = load_node_params(self, InverterControllerParams, exclude=_NODE_PARAMS)
        self.core = InverterController(params, side, tc_s, ts_s)
        self.side = side
        name = params.torque_controller
        self._enc = messages.command_encoder(name, command_names(name))
        self._i = tuple(WHEEL_NAMES.index(w) for w in SIDE_WHEELS[side])
        self._i_ref = WHEEL_NAMES.index(SIDE_WHEELS[side][0])
        self._pub = publisher(self, JointState, command_topic(side))
        self.create_subscription(JointTrajectory, DIFFERENTIAL_TOPIC, self._on_ref, LOOP_QOS,
                                 raw=True)
        self.create_subscription(JointState, WHEELS_TOPIC, self._on_wheels, LOOP_QOS, raw=True)
        if exchange == 'switching':
            import numpy as np
            self._out = np.zeros(3, dtype=np.int64)
            self._meas = np.zeros(N_MEAS)
            self._ts_ns = int(round(ts_s * 1e9))
            self._periods = int(round(tc_s / ts_s))
            self._enc_sw = messages.switching_encoder()
            self._enc_law = messages.law_state_encoder(name, law_names(name)[1])
            self._pub_sw = publisher(self, JointState, switching_topic(side))
            self._pub_law = publisher(self, JointState, law_state_topic(side))
            self.create_subscription(JointState, measurement_topic(side), self._on_meas,
                                     LOOP_QOS, raw=True)
            self._last_sw = (None, b'')
            self._last_law: bytes | None = None
        #: (reference, rate) by period start: references run a vehicle period ahead
        self._refs: dict[int, tuple[float, float]] = {}
        self._dec_wheels, self._dec_meas = (JointStateDecoder().decode for _ in range(2))
        self._wheels: tuple | None = None
        self._last = (None, b'')
        self._run_end = RunEnd(self, tc_s)

    def unfinished(self) -> str | None:
        return self._run_end.unfinished(self._last[0])

    def _on_ref(self, data: bytes) -> None:
        t_ns, _f, _n, points = decode_joint_trajectory(data)
        _p, vel, acc, _e, _d = points[0]
        self._refs[t_ns] = (float(vel[self._i_ref]), float(acc[self._i_ref]))
        if self._wheels is not None and self._wheels[0] != self._last[0]:
            # a step that waited for this reference (normally it came a period ahead, and a
            # step already answered is not answered again)
            self._try_step()

    def _on_wheels(self, data: bytes) -> None:
        t_ns, _f, _n, _p, vel, _e = self._dec_wheels(data)
        self._wheels = (t_ns, float(vel[self._i[0]]), float(vel[self._i[1]]))
        self._try_step()

    def _on_meas(self, data: bytes) -> None:
        """Switching mode: the law once per period on the plant's measurement (a repeated
        period gets the cached answer); after a tick's last period, the law state."""
        t_ns, _f, _n, meas, _v, _e = self._dec_meas(data)
        if t_ns != self._last_sw[0]:
            law = self.core.law
            self._meas[:] = meas
            law.fn(law.state, law.params, law.table, self._meas, self._out)
            self._last_sw = (t_ns, self._enc_sw.encode(t_ns, [float(v) for v in self._out]))
            last = (t_ns // self._ts_ns) % self._periods == self._periods - 1
            # the state at the tick's end, for the plant's /plant/state
            self._last_law = self._enc_law.encode(t_ns + self._ts_ns,
                                                  law.state.tolist()) if last else None
        if self._last_law is not None:
            self._pub_law.publish(self._last_law)
        self._pub_sw.publish(self._last_sw[1])

    def _try_step(self) -> None:
        if self._wheels is None:
            return
        t_ns = self._wheels[0]
        t_ref = t_ns - t_ns % self._tv_ns       # the vehicle period's reference
        if t_ref not in self._refs:
            return
        if t_ns != self._last[0]:
            if self._last[0] is not None and t_ns < self._last[0]:
                return              # an old step: its answer went out already
            ref, rate = self._refs[t_ref]
            command = self.core.tick(reference_at(ref, rate, t_ns - t_ref), self._wheels[1],
                                     self._wheels[2])
            self._last = (t_ns, self._enc.encode(t_ns, command))
            for old in [t for t in self._refs if t < t_ref]:
                del self._refs[old]
        self._pub.publish(self._last[1])


def main() -> None:
    sys.exit(run_node(InverterControllerNode, params_for=CONTROLLER_FILE_NODES))


if __name__ == '__main__':
    main()

"""The topic contract of the rig: every topic, its type, fields, units, rate and who talks.

This module is the one place that defines it; docs/topics.md is generated from :data:`TOPICS`
(``python -m ev_common.topics``) and a test checks that the two agree. Only standard interfaces
(common_interfaces, rosgraph_msgs). Scalar signals that have no standard message of their own
travel as *named channels* in a ``sensor_msgs/msg/JointState``: ``name[i]`` is the channel
(with its unit in the name) and ``position[i]`` its value; per-wheel signals use the wheel names
fl, fr, rl, rr with ``velocity`` in rad/s and ``effort`` in N m, as JointState means them.
A reference with its rate is a one-point ``trajectory_msgs/msg/JointTrajectory`` (velocities
and accelerations of the wheels), the standard message of a setpoint with its derivative.
What only the recorder reads travels in blocks, one message per vehicle period: a
``std_msgs/msg/Float64MultiArray`` of rows (ticks, or switching periods) whose ``dim[1].label``
names the columns, the first being ``t_s``.

Every message carries the simulated time of its step in its header stamp (sim time, the
plant's /clock); a bag's log time is that stamp too. The graph is multi-rate, as a vehicle is:
the driver and the electronic differential run at the vehicle period Tv (``sim.tv_s``), the
inverter controllers and the plant at the control tick Tc (``sim.tc_s``), the switching laws at
Ts; :data:`SCHEDULES` says which stamps each topic carries.
"""
from __future__ import annotations

import dataclasses

#: The contract's version, in every bag's metadata (``rig.contract``): 3 is the multi-rate
#: contract whose vehicle-rate references carry their rate over the period (the driver's speed
#: reference rate, the differential's wheel speed references as a one-point trajectory with
#: accelerations), so that the tick-rate speed loops follow a ramp within the period; 2 held
#: the references as a staircase; 1 had every topic per tick. The analysis refuses bags of
#: another version.
CONTRACT_VERSION = 3

WHEEL_NAMES = ('fl', 'fr', 'rl', 'rr')
SIDES = ('left', 'right')
#: Wheels of each inverter (front, rear): left feeds fl and rl, right fr and rr.
SIDE_WHEELS = {'left': ('fl', 'rl'), 'right': ('fr', 'rr')}

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
BYTE_ARRAY = 'std_msgs/msg/UInt8MultiArray'
CLOCK = 'rosgraph_msgs/msg/Clock'

#: Road surfaces the driver may name; 'default' is the plant's configured tyre. The index into
#: this tuple is a ``surface_index_<wheel>`` channel of /driver/command.
SURFACE_NAMES = ('default', 'dry', 'wet', 'snow', 'ice')
#: Channels of /driver/command (position[i]): the surface under each wheel, fl fr rl rr, last.
#: ``speed_reference_rate_m_per_s2`` is the speed reference's rate over the vehicle period the
#: command starts (ev_driver.profiles: 0 over a period that holds a step).
DRIVER_CHANNELS = ('speed_reference_m_per_s', 'speed_reference_rate_m_per_s2',
                   'steering_angle_rad', 'grade_rad',
                   *(f'surface_index_{w}' for w in WHEEL_NAMES))
#: The last two channels of /inverter/<side>/command, after the law's parameters: friction
#: brake torque of the side's front and rear wheel (N m at the wheel, >= 0).
BRAKE_CHANNELS = ('brake_torque_n_m_front', 'brake_torque_n_m_rear')
#: Channels of /plant/state (its columns after ``t_s``); after them, the hosted laws' states
#: (:func:`law_state_channels`).
PLANT_STATE_CHANNELS = (
    'distance_m', 'soc', 'v_dc_v', 'vx_m_per_s', 'vy_m_per_s', 'yaw_rate_rad_per_s', 'x_m',
    'y_m', 'heading_rad', 'chemical_energy_j', 'battery_loss_j', 'terminal_energy_out_j',
    'terminal_energy_in_j', 'copper_loss_j', 'friction_loss_j', 'road_work_j', 'grade_work_j',
    'tyre_loss_j', 'external_work_j', 'magnetic_energy_j', 'kinetic_energy_j', 'brake_loss_j',
    'body_kinetic_energy_j', 'dc_link_energy_j',
    *(f'commutations_{side}_{leg}' for side in SIDES for leg in 'abc'),
    'inverter_conduction_loss_j', 'inverter_switching_loss_j', 'iron_loss_j',
    'pacing_overruns',
    *(f'{node}_temperature_degc_{w}' for node in ('winding', 'rotor', 'frame')
      for w in WHEEL_NAMES),
    *(f'{dev}_junction_temperature_degc_{side}_{leg}' for dev in ('igbt', 'diode')
      for side in SIDES for leg in 'abc'),
    *(f'heatsink_temperature_degc_{side}' for side in SIDES),
    *(f'trip_{field}_{side}' for field in ('protection', 'time_s', 'value', 'leg')
      for side in SIDES))


def law_state_channels(side: str, state_names: tuple[str, ...]) -> tuple[str, ...]:
    """/plant/state channels of side ``side``'s law state: ``<side>_<state name>``."""
    return tuple(f'{side}_{n}' for n in state_names)


#: Channels of /inverter/<side>/measurement: the switching-law measurement, layout MS_* of
#: ev_common.switching (front motor k = 0, rear k = 1).
MEASUREMENT_CHANNELS = ('t_s', 'v_dc_v', 'i_a_a_front', 'i_b_a_front', 'i_c_a_front',
                        'omega_m_rad_per_s_front', 'i_a_a_rear', 'i_b_a_rear', 'i_c_a_rear',
                        'omega_m_rad_per_s_rear', 'v_dc_mean_v',
                        'winding_temperature_degc_front', 'winding_temperature_degc_rear',
                        'junction_temperature_degc', 'trip')
#: Channels of /inverter/<side>/switching.
SWITCHING_CHANNELS = ('s_a', 's_b', 's_c')
#: Topics that exist only in switching exchange mode (the law runs in the controllers).
SWITCHING_MODE_TOPICS = ('/inverter/left/measurement', '/inverter/right/measurement',
                         '/inverter/left/switching', '/inverter/right/switching',
                         '/inverter/left/law_state', '/inverter/right/law_state')


#: Schedules of a topic (Topic.schedule), what the recorder checks a run's record against,
#: for a run of N ticks of Tc and M = N Tc / Tv vehicle periods:
#: 'vehicle_input': t_0, Tv, .. (M - 1) Tv, and M Tv if the graph answered the final clock;
#: 'vehicle_output': Tv .. M Tv; 'vehicle_state': 0 .. M Tv (also published before the first
#: tick); 'tick_input': t_0 .. t_N-1 (and t_N if the graph answered the final state);
#: 'tick_output': t_1 .. t_N; 'tick_state': t_0 .. t_N; 'switching': per switching period
#: (switching exchange mode only).
SCHEDULES = ('vehicle_input', 'vehicle_output', 'vehicle_state', 'tick_input', 'tick_output',
             'tick_state', 'switching')

#: The ROS 2 distribution the rig's interfaces and bags are for (bag metadata ``rosbag2``).
ROS_DISTRO = 'jazzy'


@dataclasses.dataclass(frozen=True)
class OfferedQos:
    """The QoS a topic's publisher offers, in rmw's policy names (what rosbag2 records as
    a topic's ``offered_qos_profiles``). Deadline, lifespan and the liveliness lease are the
    rmw's defaults, which Fast DDS reports as infinite."""

    history: str
    depth: int
    reliability: str
    durability: str
    liveliness: str = 'automatic'


#: Every publisher of the rig: a deep, transient-local, reliable history, so that a recorder
#: outside the loop that falls behind for a while, or whose match with a publisher completes
#: only after that publisher's first messages, still gets every message (ev_common.ros).
PUBLISHER_QOS = OfferedQos(history='keep_last', depth=1000, reliability='reliable',
                           durability='transient_local')


@dataclasses.dataclass(frozen=True)
class Topic:
    name: str
    type: str
    fields: str
    units: str
    rate: str
    publisher: str
    subscribers: str
    schedule: str

    def __post_init__(self) -> None:
        assert self.schedule in SCHEDULES, self.schedule


def command_topic(side: str) -> str:
    return f'/inverter/{side}/command'


def law_state_topic(side: str) -> str:
    return f'/inverter/{side}/law_state'


def measurement_topic(side: str) -> str:
    return f'/inverter/{side}/measurement'


def switching_topic(side: str) -> str:
    return f'/inverter/{side}/switching'


CLOCK_TOPIC = '/clock'
DRIVER_TOPIC = '/driver/command'
DIFFERENTIAL_TOPIC = '/differential/wheel_speed_reference'
WHEELS_TOPIC = '/plant/wheels'
PLANT_STATE_TOPIC = '/plant/state'
SAMPLES_TOPIC = '/plant/samples'

TOPICS: tuple[Topic, ...] = (
    Topic(CLOCK_TOPIC, CLOCK, 'clock', 's', 'per vehicle period Tv (at its start; also t_0)',
          'plant', 'driver (and any node on sim time)', 'vehicle_state'),
    Topic(DRIVER_TOPIC, JOINT_STATE, 'name/position: ' + ', '.join(DRIVER_CHANNELS),
          'm/s, m/s2 (over the period; 0 over a period with a step), rad (> 0 turns right), '
          'rad (> 0 uphill), index into SURFACE_NAMES per wheel',
          'per vehicle period Tv (at its start; sent one period ahead)', 'driver',
          'differential, plant (held for the period)', 'vehicle_input'),
    Topic(DIFFERENTIAL_TOPIC, JOINT_TRAJECTORY, 'joint_names: fl fr rl rr; one point: '
          'velocities: wheel speed reference at the period\'s start, accelerations: its rate '
          'over the period, time_from_start 0; the reference at tick t_k of the period is '
          'velocity + acceleration (t_k - t_j)', 'rad/s, rad/s2',
          'per vehicle period Tv (at its start)', 'differential',
          'inverter controllers (a ramp over the period)', 'vehicle_input'),
    *(Topic(command_topic(side), JOINT_STATE,
            'header.frame_id: law name; name/position: the law\'s parameters (torque '
            'references of the front and rear motor first), then '
            + ', '.join(BRAKE_CHANNELS), 'as named (N m, Wb, s, ohm)',
            'per tick Tc (start)', f'inverter controller {side}',
            'plant (the law in tick mode, the brakes in both); the recorder through '
            '/plant/exchange', 'tick_input')
      for side in SIDES),
    Topic(WHEELS_TOPIC, JOINT_STATE, 'name: fl fr rl rr; velocity: wheel speed; effort: motor '
          'electromagnetic torque', 'rad/s, N m', 'per tick Tc (end; also t_0)', 'plant',
          'inverter controllers; the recorder through /plant/exchange', 'tick_state'),
    Topic(PLANT_STATE_TOPIC, MULTI_ARRAY, 'dim[0] tick (rows), dim[1] channels (label: comma-'
          'separated names): t_s (the tick\'s end), ' + ', '.join(PLANT_STATE_CHANNELS)
          + ', then each side\'s law state as <side>_<name> (estimated fluxes and torques, '
          'comparator states, master; left first); one row per tick of the vehicle period',
          's, then as named; energies are integrals since the start (J), terminal energy '
          'drawn and returned metered per tick (the sign of the tick\'s net terminal energy); '
          'commutations: switch-state changes of each inverter leg since the start (1); '
          'pacing_overruns: ticks of a run paced at real time that started late, since the '
          'start (1; 0 when not paced); temperatures: each motor\'s thermal nodes, each inverter '
          'leg\'s hotter IGBT and hotter diode junction, each inverter\'s heatsink (degC); '
          'trips: each inverter\'s latched trip, its protection (0 none, 1 overcurrent, 2 '
          'DC-link overvoltage, 3 junction over-temperature), time (s), value (A, V or degC) '
          'and leg (0 a, 1 b, 2 c; -1 the DC link)',
          'per vehicle period Tv (end), Tv/Tc rows; also t_0, one row', 'plant', 'recorder',
          'vehicle_state'),
    Topic(SAMPLES_TOPIC, MULTI_ARRAY, 'dim[0] period (rows), dim[1] fields (label: comma-'
          'separated field names, ev_plant.layout.SAMPLE_FIELDS); one row per switching period '
          'of the vehicle period', 'as named', 'per vehicle period Tv (end), Tv/Ts rows',
          'plant', 'recorder', 'vehicle_output'),
    *(Topic(law_state_topic(side), JOINT_STATE, 'header.frame_id: law name; name/position: '
            'the law\'s state (estimated fluxes and torques, comparator states, master)',
            'as named', 'per tick Tc (end), switching mode only',
            f'inverter controller {side} (it hosts the law in switching mode)',
            'plant (into /plant/state); the recorder through /plant/exchange',
            'tick_output')
      for side in SIDES),
    *(Topic(measurement_topic(side), JOINT_STATE, 'name/position: '
            + ', '.join(MEASUREMENT_CHANNELS), 's, V, A, rad/s, degC, trip: 0 or the '
            'protection that tripped the inverter (the law\'s meas vector)',
            'per switching period Ts, switching mode only', 'plant',
            f'inverter controller {side}; the recorder through /plant/exchange',
            'switching') for side in SIDES),
    *(Topic(switching_topic(side), JOINT_STATE, 'name/position: s_a, s_b, s_c', '1 (0 or 1)',
            'per switching period Ts, switching mode only', f'inverter controller {side}',
            'plant; the recorder through /plant/exchange', 'switching')
      for side in SIDES),
)
TOPIC_BY_NAME = {t.name: t for t in TOPICS}

#: The topics the plant exchanges with the inverter controllers tick by tick (or switching
#: period by switching period) and relays to the recorder on EXCHANGE_TOPIC: the recorder
#: then takes one message per vehicle period instead of three or more per tick, and the
#: loop's messages have one reader fewer.
RELAYED_TOPICS = (WHEELS_TOPIC, *(command_topic(side) for side in SIDES),
                  *SWITCHING_MODE_TOPICS)
EXCHANGE_TOPIC = '/plant/exchange'

#: Topics of the graph that carry other topics' messages and are not themselves recorded.
TRANSPORT_TOPICS: tuple[Topic, ...] = (
    Topic(EXCHANGE_TOPIC, BYTE_ARRAY, 'data: the serialized messages (CDR) of the relayed '
          'topics, one after the other, in the order the plant published or used them; '
          'dim[i]: label the topic of message i, size its length and stride its offset in '
          'data (bytes); the relayed topics: ' + ', '.join(RELAYED_TOPICS),
          'bytes', 'per vehicle period Tv (at its start, with what the plant published and '
          'used since the last one; also t_0, and at a run\'s end or stop)', 'plant',
          'recorder (which records each message on its own topic)', 'vehicle_state'),
)
#: Every topic of the graph, recorded or transport, by name.
GRAPH_TOPIC_BY_NAME = {t.name: t for t in (*TOPICS, *TRANSPORT_TOPICS)}


def _table(topics: tuple[Topic, ...]) -> str:
    head = ('| topic | type | fields | units | rate | publisher | subscribers |\n'
            '|---|---|---|---|---|---|---|\n')
    return head + ''.join(
        f'| `{t.name}` | `{t.type}` | {t.fields} | {t.units} | {t.rate} | {t.publisher} | '
        f'{t.subscribers} |\n' for t in topics)


def markdown_table() -> str:
    """The recorded topics' table."""
    return _table(TOPICS)


def transport_table() -> str:
    """The transport topics' table (not recorded)."""
    return _table(TRANSPORT_TOPICS)


if __name__ == '__main__':
    print(markdown_table(), end='')
    print()
    print(transport_table(), end='')

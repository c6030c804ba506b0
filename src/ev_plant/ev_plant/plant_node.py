"""Plant node: the time master of the graph (tick exchange mode).

Startup: waits until every node of ``expected_nodes`` is up and every topic it publishes or
reads is matched, so that no message is lost to discovery. Then, per control tick k:

1. publishes /plant/wheels stamped t_k; at the start of a vehicle period (t_k a multiple of
   Tv) also /clock, the finished period's /plant/state (one row per tick, with both laws'
   states) and /plant/samples (one row per switching period), and /plant/exchange, the
   messages of the loop it published and used since the last one, for the recorder; before
   the first tick the initial /plant/state, one row;
2. waits for both /inverter/<side>/command stamped t_k and, at the start of a vehicle period,
   /driver/command stamped t_k (held for the period's ticks); a node that does not answer
   within ``step_timeout_s`` stops the run with an error naming it;
3. advances one tick, hosting both switching laws (ev_plant.host.PlantHost): the state
   changes only when every input of the step is in, and a NaN in a command is rejected.

Parameters: the ``plant`` section of ros2_ws/config/plant.yaml (strict: a wrong key stops the
node naming it) plus ``duration_s``, ``step_timeout_s``, ``start_timeout_s``, ``expected_nodes``,
``real_time`` and ``overrun_tolerance_s`` (paced mode, ev_common.pacing: each tick's state goes
out no earlier than its due wall time; late ticks are counted in /plant/state's
``pacing_overruns`` and logged at the end), ``relay`` (the recorder's loop messages through
/plant/exchange, or its own subscriptions).
"""
from __future__ import annotations

import sys
import time

import numpy as np
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt8MultiArray

from ev_common import messages
from ev_common.cdr import JointStateDecoder, encode_clock, encode_relay
from ev_common.config import PLANT_FILE_NODES, ConfigError, config_dir, read_layered_params
from ev_common.node_process import HEARTBEAT_PARAM, Heartbeat
from ev_common.pacing import Pacer
from ev_common.plugins import require_hostable, torque_controller
from ev_common.realtime import describe_self, granted
from ev_common.ros import (
    LOOP_QOS,
    NodeFault,
    StopFlag,
    WaitLoop,
    declare,
    load_node_params,
    publisher,
    run_node,
    stamp_ns,
)
from ev_common.topics import (
    CLOCK_TOPIC,
    DIFFERENTIAL_TOPIC,
    DRIVER_CHANNELS,
    DRIVER_TOPIC,
    EXCHANGE_TOPIC,
    PLANT_STATE_TOPIC,
    SAMPLES_TOPIC,
    SIDES,
    WHEELS_TOPIC,
    command_topic,
    law_state_topic,
    measurement_topic,
    switching_topic,
)
from ev_plant.host import PeriodRecord, PlantHost
from ev_plant.laws import fixed_switches
from ev_plant.layout import SAMPLE_FIELDS, SAMPLE_NAMES
from ev_plant.params import PlantParams
from ev_plant.plant import PlantError

_NODE_PARAMS = ('duration_s', 'step_timeout_s', 'start_timeout_s', 'expected_nodes',
                'controllers_file', 'exchange', 'torque_controller', 'real_time',
                'overrun_tolerance_s', 'pacing_report_file', 'relay', HEARTBEAT_PARAM)
#: Who publishes each input (for the error that names a missing node).
_INPUT_OWNERS = {DRIVER_TOPIC: '/driver', command_topic('left'): '/left/inverter_controller',
                 command_topic('right'): '/right/inverter_controller'}
_OWNERS = {**_INPUT_OWNERS, **{t(side): f'/{side}/inverter_controller' for side in SIDES
                               for t in (switching_topic, law_state_topic)}}
#: The inputs of a tick inside a vehicle period, and of the first tick of one.
_TICK_INPUTS = (command_topic('left'), command_topic('right'))
_VEHICLE_INPUTS = (DRIVER_TOPIC, *_TICK_INPUTS)


class PlantNode(Node):
    def __init__(self) -> None:
        super().__init__('plant', automatically_declare_parameters_from_overrides=True)
        self.duration_s = declare(self, 'duration_s', 20.0, 'simulated time to run (s)')
        self._trips_logged = 0
        self.step_timeout_s = declare(self, 'step_timeout_s', 1.0,
                                      'wall time a step may wait for its commands (s)')
        self.start_timeout_s = declare(self, 'start_timeout_s', 60.0,
                                       'wall time to wait for the other nodes at start (s)')
        self.heartbeat_file = declare(self, HEARTBEAT_PARAM, '',
                                      'a file to touch every 0.5 s of wall time while the '
                                      'plant makes progress (the launcher\'s watchdog); '
                                      '\'\': none')
        self.exchange = declare(self, 'exchange', 'tick',
                                'tick: host the laws, one exchange per tick; switching: one '
                                'exchange per switching period, the controllers run the laws')
        if self.exchange not in ('tick', 'switching'):
            raise ConfigError(f'node plant: parameter exchange must be tick or switching, got '
                              f'{self.exchange!r}')
        self.expected_nodes = list(declare(
            self, 'expected_nodes', ['/driver', '/differential', '/left/inverter_controller',
                                     '/right/inverter_controller', '/recorder'],
            'fully qualified names of the nodes the run needs'))
        controllers_file = declare(
            self, 'controllers_file', '',
            'controllers.yaml whose torque_controller the kernel is compiled for at start '
            '(empty: ros2_ws/config/controllers.yaml)')
        params: PlantParams = load_node_params(self, PlantParams, exclude=_NODE_PARAMS)
        ts = params.sim.ts_s
        # the host instantiates the law a command names; its parameters come with every command
        torque = declare(self, 'torque_controller', '',
                         'law to compile the kernel for at start (empty: the controllers '
                         'file\'s); any law a command names is hosted')
        files = controllers_file or str(config_dir() / 'controllers.yaml')
        self.law_name = torque or read_layered_params(
            files, 'inverter_controller').get('torque_controller', '')
        # the law's plug-in reads its parameters from the same files (ev_common.plugins: the
        # plant does not import the package that defines a law)
        self.host = PlantHost(params, lambda name: torque_controller(name).host(name, files, ts))
        torque_controller(self.law_name)        # a named error now, not at the first step
        require_hostable(self.law_name, self.exchange)
        self.tc_ns = int(round(params.sim.tc_s * 1e9))
        self.n_ticks = int(round(self.duration_s * 1e9 / self.tc_ns))
        self.ticks_done = 0
        self.tv_ns = int(round(params.sim.tv_s * 1e9))
        #: the vehicle period's states and samples so far (published at its end), and the
        #: driver's command, held for the period
        self._period = PeriodRecord(params.sim.ticks_per_vehicle_period,
                                    params.sim.periods_per_tick, len(SAMPLE_FIELDS))
        self._driver: list[float] | None = None
        real_time = declare(self, 'real_time', False,
                            'pace the run so that simulated time follows the wall clock (each '
                            'tick\'s state goes out no earlier than t_0 + t); false: as fast '
                            'as the lockstep goes')
        tolerance = declare(self, 'overrun_tolerance_s', 2e-4,
                            'with real_time: a tick whose state is ready later than its due '
                            'time by more than this is an overrun (s)')
        self.pacer = Pacer(params.sim.tc_s, tolerance) if real_time else None
        self.pacing_report_file = declare(
            self, 'pacing_report_file', '',
            'with real_time: where to write the lateness figures at the end (JSON, '
            'ev_common.pacing.Pacer.figures; the recorder puts them in the bag); empty: none')
        # on the loop's topics the recorder takes three messages a tick, a third of the
        # graph's takes; relayed, one a vehicle period, and the loop's messages have one
        # reader fewer
        self.relay = declare(self, 'relay', True,
                             'pass the loop\'s messages (wheels, commands; in switching mode '
                             'measurements, switching states, law states) to the recorder on '
                             f'{EXCHANGE_TOPIC}, once per vehicle period; false: the recorder '
                             'reads them on their topics (its relay parameter must agree)')
        self.relay = bool(self.relay) and '/recorder' in self.expected_nodes
        #: the loop's messages since the last /plant/exchange, as (topic, bytes)
        self._relayed: list[tuple[str, bytes]] = []
        self._pubs = {t: publisher(self, m, t) for t, m in (
            (CLOCK_TOPIC, Clock), (WHEELS_TOPIC, JointState),
            (PLANT_STATE_TOPIC, Float64MultiArray), (SAMPLES_TOPIC, Float64MultiArray))}
        if self.relay:
            self._pubs[EXCHANGE_TOPIC] = publisher(self, UInt8MultiArray, EXCHANGE_TOPIC)
        self._inputs: dict[str, dict[int, bytes]] = {t: {} for t in _INPUT_OWNERS}
        #: one decoder per input topic (each topic keeps its layout from step to step)
        self._decode = {t: JointStateDecoder().decode for t in _OWNERS}
        for topic in _INPUT_OWNERS:
            self.create_subscription(JointState, topic, self._store(topic), LOOP_QOS, raw=True)
        self._enc_wheels = messages.wheels_encoder()
        self._enc_samples = messages.samples_encoder(list(SAMPLE_NAMES))
        #: the law each side's state channels are named for, and the /plant/state encoder
        self._state_laws = (self.law_name, self.law_name)
        names = torque_controller(self.law_name).state_names
        self._enc_state = messages.plant_state_encoder(names, names)
        #: switching mode: the law states the controllers sent for the tick's end
        self._law_states: list[list[float]] | None = None
        if self.exchange == 'switching':
            self._fixed = {side: fixed_switches() for side in SIDES}
            self._enc_meas = messages.measurement_encoder()
            self.ts_ns = int(round(ts * 1e9))
            for side in SIDES:
                self._pubs[measurement_topic(side)] = publisher(self, JointState,
                                                                measurement_topic(side))
                for topic in (switching_topic(side), law_state_topic(side)):
                    box = self._inputs[topic] = {}
                    self.create_subscription(JointState, topic, self._put(box), LOOP_QOS,
                                             raw=True)

    def _store(self, topic: str):
        return self._put(self._inputs[topic])

    @staticmethod
    def _put(box: dict):
        def cb(data: bytes) -> None:
            box[stamp_ns(data)] = data
        return cb

    # --- startup --------------------------------------------------------------------------
    def _graph_ready(self) -> list[str]:
        """What is still missing before the first step (empty when ready): the expected nodes,
        and on every topic of the loop as many publishers and subscribers as the contract has
        (graph-wide counts, so matches between the other nodes are seen too)."""
        names = {f'{ns.rstrip("/")}/{n}' for n, ns in self.get_node_names_and_namespaces()}
        missing = [n for n in self.expected_nodes if n not in names]
        rec = int('/recorder' in self.expected_nodes)
        # the recorder reads the loop's topics itself unless the plant relays them
        loop = 0 if self.relay else rec
        subs = {CLOCK_TOPIC: 1 + rec, DRIVER_TOPIC: 2 + rec, DIFFERENTIAL_TOPIC: 2 + rec,
                WHEELS_TOPIC: 2 + loop, command_topic('left'): 1 + loop,
                command_topic('right'): 1 + loop}
        if self.exchange == 'switching':
            subs.update({law_state_topic(side): 1 + loop for side in SIDES})
        for topic, n in subs.items():
            if self.count_subscribers(topic) < n:
                missing.append(f'{n} subscribers on {topic}')
            if self.count_publishers(topic) < 1:
                missing.append(f'a publisher on {topic}')
        if self.exchange == 'switching':
            for side in SIDES:
                if self.count_subscribers(measurement_topic(side)) < 1 + loop:
                    missing.append(f'{1 + loop} subscribers on {measurement_topic(side)}')
                if self.count_publishers(switching_topic(side)) < 1:
                    missing.append(f'a publisher on {switching_topic(side)}')
        if rec:
            for topic in (PLANT_STATE_TOPIC, SAMPLES_TOPIC,
                          *((EXCHANGE_TOPIC,) if self.relay else ())):
                if self.count_subscribers(topic) < 1:
                    missing.append(f'the recorder on {topic}')
        return missing

    def wait_for_graph(self, spin_once) -> None:
        deadline = time.monotonic() + self.start_timeout_s
        while True:
            missing = self._graph_ready()
            if not missing:
                break
            if time.monotonic() > deadline:
                raise NodeFault(f'plant: after {self.start_timeout_s:g} s still missing: '
                                f'{", ".join(missing)}')
            spin_once(0.05)
        # a publisher seen here may not see us yet: let discovery settle on both sides
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            spin_once(0.05)

    # --- the loop ---------------------------------------------------------------------------
    def publish_state(self, t_ns: int) -> None:
        """The outputs at t_ns: the wheels every tick; at the start of a vehicle period the
        clock and the finished period's states and samples."""
        speeds, torques = self.host.wheel_outputs()
        self._wheels = self._enc_wheels.encode(t_ns, (), speeds.tolist(), torques.tolist())
        # the wheel speeds first: they are what the next step waits for (the controllers'
        # answer); the rest only feeds the driver's preview and the recorder
        self._pubs[WHEELS_TOPIC].publish(self._wheels)
        self.relayed(WHEELS_TOPIC, self._wheels)
        self._period.add_state(t_ns, self.host.state_channels(self._law_states))
        if t_ns % self.tv_ns == 0:
            self._clock = encode_clock(t_ns)
            self._pubs[CLOCK_TOPIC].publish(self._clock)
            self.publish_relay()
            self._pubs[PLANT_STATE_TOPIC].publish(self._enc_state.encode(
                self._period.take_states()))
            samples = self._period.take_samples()
            if samples is not None:
                self._pubs[SAMPLES_TOPIC].publish(self._enc_samples.encode(samples))

    def relayed(self, topic: str, data: bytes) -> None:
        """A message of the loop the plant published or used, for the next relay."""
        if self.relay:
            self._relayed.append((topic, data))

    def publish_relay(self) -> None:
        """/plant/exchange: the loop's messages since the last one (none: nothing sent)."""
        if self._relayed:
            self._pubs[EXCHANGE_TOPIC].publish(encode_relay(self._relayed))
            self._relayed = []

    def republish_state(self) -> None:
        """The present step's wheels again, and the last clock (the driver answers it with
        the commands it sent for it)."""
        self._pubs[WHEELS_TOPIC].publish(self._wheels)
        self._pubs[CLOCK_TOPIC].publish(self._clock)

    def tick_inputs(self, t_ns: int) -> tuple[str, ...]:
        """The topics step t_ns waits for: both commands, and at the start of a vehicle
        period the driver's."""
        return _VEHICLE_INPUTS if t_ns % self.tv_ns == 0 else _TICK_INPUTS

    def wait_inputs(self, t_ns: int, spin_once, republish,
                    topics: tuple[str, ...] = _VEHICLE_INPUTS) -> dict[str, bytes]:
        """The inputs of step t_ns (default: the three commands). The step's outputs are
        published again every quarter of the timeout while inputs are missing (a message lost
        to a late match); the other nodes answer a repeated step from their cache, so nothing
        runs twice. The first step may wait ``start_timeout_s``: a publisher the plant sees in
        the graph may not have matched its subscription yet, and a late match drops what was
        sent before it (the re-sends then get through)."""
        start = time.monotonic()
        timeout = self.start_timeout_s if t_ns == 0 else self.step_timeout_s
        deadline = start + timeout
        next_resend = start + 0.25 * self.step_timeout_s
        while True:
            ready = {t: self._inputs[t][t_ns] for t in topics if t_ns in self._inputs[t]}
            if len(ready) == len(topics):
                for t in topics:
                    box = self._inputs[t]
                    for old in [s for s in box if s <= t_ns]:
                        del box[old]
                return ready
            now = time.monotonic()
            if now > next_resend and now < deadline:
                republish()
                next_resend = now + 0.25 * self.step_timeout_s
            if now > deadline:
                missing = [f'{_OWNERS[t]} ({t})' for t in topics if t not in ready]
                raise NodeFault(f'plant: no input for t = {t_ns * 1e-9:.6f} s within '
                                f'{timeout:g} s from {", ".join(missing)}; '
                                'stopping the run')
            spin_once(0.01)

    def step(self, t_ns: int, inputs: dict[str, bytes], spin_once=None) -> None:
        if DRIVER_TOPIC in inputs:
            _t, _f, names, driver, _v, _e = self._decode[DRIVER_TOPIC](inputs[DRIVER_TOPIC])
            if tuple(names) != DRIVER_CHANNELS:
                raise NodeFault(f'plant: {DRIVER_TOPIC} channels {names}, expected '
                                f'{list(DRIVER_CHANNELS)}')
            self._driver = driver.tolist()
        t_next = t_ns + self.tc_ns
        try:
            laws = []
            for side in SIDES:
                # relayed before it is checked: a rejected command belongs in the bag
                self.relayed(command_topic(side), inputs[command_topic(side)])
            for side in SIDES:
                _t, law, _n, params, _v, _e = self._decode[command_topic(side)](
                    inputs[command_topic(side)])
                self.host.set_law_command(side, law, params)
                laws.append(law)
            if tuple(laws) != self._state_laws:
                # new state columns: the rows so far go out under the old ones
                states = self._period.take_states()
                if states is not None:
                    self._pubs[PLANT_STATE_TOPIC].publish(self._enc_state.encode(states))
                self._state_laws = tuple(laws)
                self._enc_state = messages.plant_state_encoder(
                    *(torque_controller(law).state_names for law in laws))
            if self.exchange == 'tick':
                samples = self.host.step(self._driver).array
            else:
                samples = self.switching_periods(self._driver, spin_once, t_next)
        except (PlantError, ValueError) as exc:
            raise NodeFault(f'plant: {exc}') from None
        self._period.add_samples(samples)
        if self.host.plant.tripped > self._trips_logged:
            trips = self.host.plant.trips()
            for event in trips[self._trips_logged:]:
                # a result, not a fault: the run goes on with that inverter's gates off
                self.get_logger().warning(f'trip: {event}')
            self._trips_logged = len(trips)
        if self.pacer is not None and self.pacer.wait(t_next // self.tc_ns):
            self.host.pacing_overruns += 1
        self.publish_state(t_next)

    def switching_periods(self, driver: list[float], spin_once, t_next: int):
        """One tick in switching exchange mode: per period, send each controller what its law
        measures, wait for its switching state, advance one period with those states; at the
        end, the laws' states the controllers sent (they go into /plant/state). The
        measurement is the kernel's own (Plant.measure), so the law sees exactly the values it
        would see hosted in the kernel."""
        plant = self.host.plant
        road = self.host.road(driver)
        rows = []
        for _j in range(plant.params.sim.periods_per_tick):
            t_p = plant.period_index * self.ts_ns
            meas = dict(zip(SIDES, plant.measure()))
            msgs = {side: self._enc_meas.encode(t_p, meas[side].tolist()) for side in SIDES}

            def send() -> None:
                for side in SIDES:
                    self._pubs[measurement_topic(side)].publish(msgs[side])
            send()
            for side in SIDES:
                self.relayed(measurement_topic(side), msgs[side])
            got = self.wait_inputs(t_p, spin_once, send,
                                   tuple(switching_topic(s) for s in SIDES))
            for side in SIDES:
                self.relayed(switching_topic(side), got[switching_topic(side)])
                _t, _f, _n, sw, _v, _e = self._decode[switching_topic(side)](
                    got[switching_topic(side)])
                self._fixed[side].params[:3] = sw
            rows.append(plant.advance_periods(self._fixed['left'], self._fixed['right'], road,
                                              1).array)
        samples = np.concatenate(rows)
        self.host.tick_done(samples)
        got = self.wait_inputs(t_next, spin_once, send, tuple(law_state_topic(s) for s in SIDES))
        for side in SIDES:
            self.relayed(law_state_topic(side), got[law_state_topic(side)])
        self._law_states = [
            self._decode[law_state_topic(side)](got[law_state_topic(side)])[3].tolist()
            for side in SIDES]
        return samples

    def unfinished(self) -> str | None:
        """The run's state when a signal stopped it before its end (run_node: exit 4)."""
        if self.ticks_done >= self.n_ticks:
            return None
        return (f'{self.ticks_done} of {self.n_ticks} ticks done (t = '
                f'{self.ticks_done * self.tc_ns * 1e-9:.6f} of {self.duration_s:g} s)')


def _flush(node: PlantNode, timeout_s: float, topics=None) -> None:
    """Wait until every subscriber has acknowledged what the plant published on ``topics``
    (all by default), at most ``timeout_s`` per publisher."""
    from rclpy.duration import Duration
    for topic, pub in node._pubs.items():
        if topics is None or topic in topics:
            pub.wait_for_all_acked(Duration(seconds=timeout_s))


#: Set by SIGINT / SIGTERM (ev_common.ros.run_node's own signals): the plant stops stepping at
#: the next wait with its context alive, so that it can flush what it published.
_STOP = StopFlag()


def spin(node: PlantNode) -> None:
    loop = WaitLoop(node)
    # every wait and every tick says the plant is alive (ev_common.node_process.Heartbeat)
    beat = Heartbeat(node.heartbeat_file).beat if node.heartbeat_file else (lambda: None)

    def spin_once(timeout: float) -> None:
        if _STOP.set:
            raise KeyboardInterrupt
        beat()
        loop.spin_once(timeout)

    node.wait_for_graph(spin_once)
    n_ticks = node.n_ticks
    # compile the kernel before the first step, not inside it: for the configured law, or in
    # switching mode for the fixed switch states the controllers send (a law the kernel
    # never runs, such as an FMU's, need not be compilable)
    tick_mode = node.exchange == 'tick'
    node.host.prepare(node.law_name, [0.0, 0.0, 0.0, 0.0], compile=tick_mode)
    if not tick_mode:
        node.host.plant.compile(node._fixed['left'], node._fixed['right'],
                                node.host.road([0.0, 0.0, 0.0, 0.0]))
    node.get_logger().info(f'starting: {n_ticks} ticks of {node.tc_ns * 1e-6:g} ms')
    # the stepping time starts with the pacing (the first publish may take milliseconds; a
    # paced run's restarts at its anchor): a paced run's time is then at least its simulated
    # time
    t0 = time.perf_counter()
    if node.pacer is not None:
        node.pacer.start()
    node.publish_state(0)
    # progress in the log every 10 % of a run longer than a minute of simulated time
    tenth = n_ticks // 10 if node.duration_s > 60.0 else n_ticks + 1
    try:
        for k in range(n_ticks):
            if _STOP.set:
                raise KeyboardInterrupt
            t_ns = k * node.tc_ns
            beat()
            inputs = node.wait_inputs(t_ns, spin_once, node.republish_state,
                                      node.tick_inputs(t_ns))
            if k == 0 and node.pacer is not None:
                # the first round trip is every node's warm-up: the pacing, and a paced
                # run's stepping time, start after it
                node.pacer.anchor()
                t0 = time.perf_counter()
            node.step(t_ns, inputs, spin_once)
            node.ticks_done = k + 1
            if (k + 1) % tenth == 0 and k + 1 < n_ticks:
                wall = time.perf_counter() - t0
                sim = (k + 1) * node.tc_ns * 1e-9
                node.get_logger().info(
                    f'progress: {sim:.0f} of {node.duration_s:g} s simulated '
                    f'({sim / wall:.2f}x real time, ETA '
                    f'{(node.duration_s - sim) * wall / sim:.0f} s)')
    except NodeFault:
        # a fault (a silent node): what was published up to it still belongs in the bag. The
        # recorder, the only reader of the per-period topics, may still lack their last
        # messages (seen once: the last 10 /plant/state of a run whose controller was
        # killed), and they die with this process's writers. Bounded: a dead reader never
        # acknowledges; the per-tick topics have the killed node among their readers
        node.publish_relay()
        _flush(node, 0.5, (PLANT_STATE_TOPIC, SAMPLES_TOPIC, EXCHANGE_TOPIC))
        raise
    except KeyboardInterrupt:
        # stopped (the launcher stops the plant first, so the stepping ends at once): what
        # was published still belongs in the bag, and every reader is alive; bounded, as a
        # stop must land within about a second
        node.publish_relay()
        _flush(node, 0.5)
        raise
    wall = time.perf_counter() - t0
    # a run that ends inside a vehicle period still owes the recorder its last ticks; the
    # last state must reach the recorder before this process exits
    node.publish_relay()
    _flush(node, 5.0)
    node.get_logger().info(f'done: {n_ticks} ticks in {wall:.3f} s '
                           f'({node.duration_s / wall if wall else 0:.2f}x real time)')
    if node.pacer is not None:
        node.get_logger().info(node.pacer.summary())
        if node.pacing_report_file:
            # with the scheduling it ran under (ev_common.realtime), for the bag's rig.pacing
            node.pacer.write_report(node.pacing_report_file,
                                    scheduling=granted(describe_self()))


def main() -> None:
    sys.exit(run_node(PlantNode, spin, own_signals=_STOP, params_for=PLANT_FILE_NODES))


if __name__ == '__main__':
    main()

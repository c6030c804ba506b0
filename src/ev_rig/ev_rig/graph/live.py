"""The live view: the rig's topics streamed while a run goes, through the Foxglove SDK's
WebSocket server (``foxglove-sdk``), for Foxglove (open ``ws://127.0.0.1:8765``, then the
layout ``docs/foxglove/ev_rig.json``).

The messages are the bag's own bytes (CDR, with the ros2msg schemas the bag carries), so
Foxglove decodes them as it decodes the bag. The server listens on 127.0.0.1 unless told
otherwise. Rates: a viewer takes tens of messages per second per topic, and the rig makes up to
1000 per simulated second per topic at up to ten times real time, so each topic is thinned by
wall time (:data:`MAX_RATE_HZ`): the per-tick and vehicle-rate topics to at most 50 messages per
wall second, the switching-level /plant/samples (a block of 200 periods, ~100 kB) to 5. The
plant's state rows (/plant/state, one block of every tick per vehicle period) carry each tick,
so the plots of speed, SOC and energy stay whole. Nothing is thinned in the bag.
"""
from __future__ import annotations

import struct
import time
from typing import Iterable

from ev_common.topics import SAMPLES_TOPIC, Topic

#: Highest rate (messages per wall second) each topic is streamed at.
MAX_RATE_HZ = {SAMPLES_TOPIC: 5.0}
DEFAULT_RATE_HZ = 50.0
DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765


class LiveView:
    """A Foxglove WebSocket server with one channel per topic of ``topics``.

    ``message(topic, t_ns, data)`` streams one message (if its topic's rate allows it now);
    ``frame(data, entries, topics_by_channel)`` takes a composed-runner tick frame (several
    packed MCAP message records, ev_common.bag.TickFrame) and streams the records that are due.
    ``port=0`` picks a free port (``self.port`` says which)."""

    def __init__(self, topics: Iterable[Topic], host: str = DEFAULT_HOST,
                 port: int = DEFAULT_PORT, name: str = 'ev_rig') -> None:
        import foxglove
        from foxglove.websocket import Capability

        from ev_common.bag import message_definition
        self._context = foxglove.Context()
        self._channels = {}
        schemas = {}
        for t in topics:
            if t.type not in schemas:
                schemas[t.type] = foxglove.Schema(name=t.type, encoding='ros2msg',
                                                  data=message_definition(t.type).encode())
            self._channels[t.name] = foxglove.Channel(t.name, schema=schemas[t.type],
                                                      message_encoding='cdr',
                                                      context=self._context)
        try:
            # the Time capability: a viewer's timeline follows the rig's simulated time
            # (broadcast_time below), which a server without it refuses, message by message
            self._server = foxglove.start_server(name=name, host=host, port=port,
                                                 capabilities=[Capability.Time],
                                                 context=self._context)
        except Exception as exc:        # a port in use, a bad host: named, not a traceback
            raise OSError(f'live view: cannot listen on {host}:{port}: {exc}') from None
        self.host, self.port = host, self._server.port
        self._period_s = {n: 1.0 / MAX_RATE_HZ.get(n, DEFAULT_RATE_HZ) for n in self._channels}
        self._next = {n: 0.0 for n in self._channels}
        self._last_time_ns = -1

    @property
    def url(self) -> str:
        return f'ws://{self.host}:{self.port}'

    def _due(self, topic: str) -> bool:
        now = time.monotonic()
        if now < self._next.get(topic, float('inf')):
            return False
        self._next[topic] = now + self._period_s[topic]
        return True

    def message(self, topic: str, t_ns: int, data: bytes) -> None:
        if self._due(topic):
            self._channels[topic].log(data, log_time=t_ns)
            if t_ns > self._last_time_ns:
                self._last_time_ns = t_ns
                self._server.broadcast_time(t_ns)

    def frame(self, data: bytes, entries: tuple, topics_by_channel: dict[int, str]) -> None:
        """The records of a packed frame (``entries``: channel id, time slot, offset)."""
        for cid, _slot, rel in entries:
            topic = topics_by_channel[cid]
            if not self._due(topic):
                continue
            length, = struct.unpack_from('<Q', data, rel + 1)
            log_time, = struct.unpack_from('<Q', data, rel + 9 + 6)
            payload = data[rel + 9 + 22:rel + 9 + length]
            self._channels[topic].log(payload, log_time=log_time)

    def close(self) -> None:
        self._server.stop()


def parse_live(value: str) -> tuple[str, int]:
    """``--live [HOST:]PORT`` -> (host, port); bare ``--live``: 127.0.0.1:8765."""
    if not value:
        return DEFAULT_HOST, DEFAULT_PORT
    host, _, port = value.rpartition(':')
    try:
        return host or DEFAULT_HOST, int(port)
    except ValueError:
        raise ValueError(f'--live takes [HOST:]PORT, got {value!r}') from None


def layout(law_state_names: tuple[str, ...]) -> dict:
    """The Foxglove layout of docs/foxglove/ev_rig.json: the panels an engineer looks at
    first, as Plot panels on message paths of the rig's topics. /plant/state's columns are
    indexed in its first row (``data[i]``: the period's first tick), for a law with
    ``law_state_names`` (DTC's: the flux locus is its front motor's estimate)."""
    from ev_common.messages import plant_state_names
    from ev_common.topics import (
        DIFFERENTIAL_TOPIC,
        PLANT_STATE_TOPIC,
        WHEELS_TOPIC,
        command_topic,
    )
    cols = plant_state_names(law_state_names, law_state_names)

    def state(name: str) -> str:
        return f'{PLANT_STATE_TOPIC}.data[{cols.index(name)}]'

    def plot(title: str, paths: list[tuple[str, str]], **extra) -> dict:
        return {'title': title, 'paths': [{'value': v, 'label': label, 'enabled': True,
                                           'timestampMethod': 'receiveTime'}
                                          for label, v in paths],
                'showLegend': True, 'legendDisplay': 'floating', 'isSynced': True,
                'xAxisVal': 'timestamp', **extra}
    panels = {
        'Plot!speeds': plot('wheel speeds and references (rad/s)', [
            *((f'{w} speed', f'{WHEELS_TOPIC}.velocity[{i}]') for i, w in
              enumerate(('fl', 'fr', 'rl', 'rr'))),
            ('left reference', f'{DIFFERENTIAL_TOPIC}.points[0].velocities[0]'),
            ('right reference', f'{DIFFERENTIAL_TOPIC}.points[0].velocities[1]')]),
        'Plot!torque': plot('torque and its reference, left inverter (N m)', [
            ('fl torque', f'{WHEELS_TOPIC}.effort[0]'),
            ('rl torque', f'{WHEELS_TOPIC}.effort[2]'),
            ('front reference', f'{command_topic("left")}.position[0]'),
            ('rear reference', f'{command_topic("left")}.position[1]'),
            ('band', f'{command_topic("left")}.position[4]')]),
        'Plot!flux': plot('stator flux locus, left front motor (Wb)', [
            ('psi_beta', state('left_psi_beta_wb_front'))],
            xAxisVal='custom', xAxisPath={'value': state('left_psi_alpha_wb_front'),
                                          'enabled': True}),
        'Plot!bus': plot('DC bus (V) and SOC', [('v_dc', state('v_dc_v')),
                                               ('soc', state('soc'))]),
        'Plot!energy': plot('energy (J)', [
            ('chemical', state('chemical_energy_j')),
            ('copper loss', state('copper_loss_j')),
            ('iron loss', state('iron_loss_j')),
            ('inverter conduction', state('inverter_conduction_loss_j')),
            ('inverter switching', state('inverter_switching_loss_j')),
            ('kinetic', state('kinetic_energy_j'))]),
    }
    return {
        'configById': panels, 'globalVariables': {}, 'userNodes': {},
        'layout': {'direction': 'row', 'splitPercentage': 50,
                   'first': {'direction': 'column', 'first': 'Plot!speeds',
                             'second': 'Plot!torque', 'splitPercentage': 50},
                   'second': {'direction': 'column', 'splitPercentage': 40,
                              'first': 'Plot!flux',
                              'second': {'direction': 'column', 'first': 'Plot!bus',
                                         'second': 'Plot!energy', 'splitPercentage': 50}}},
    }


if __name__ == '__main__':      # python -m ev_rig.graph.live > docs/foxglove/ev_rig.json
    import json

    from ev_controllers.dtc import STATE_NAMES
    print(json.dumps(layout(STATE_NAMES), indent=2))

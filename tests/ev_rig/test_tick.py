"""The composed tick (ev_rig.compose.tick), its three ways of being called against each other: a
vehicle period per call, a tick per call (a paced or watched run) and a tick per call with the
controllers in Python before it (a plug-in's loop without a compiled form) write the same
bag, byte for byte, for every torque and speed controller in both mechanics, the friction
brakes and the loss-minimising flux included; the same errors where a run cannot go on. The
ROS graph is the independent implementation the composed runner is checked against
(tests/ev_rig/test_graph.py)."""
from pathlib import Path

import numpy as np
import pytest

import ev_controllers.inverter_controller as inverter_controller
from ev_common import messages
from ev_common.bag import read_bag
from ev_common.cdr import (
    NS_PER_S,
    BlockPacker,
    compile_packer,
    decode_joint_state,
)
from ev_controllers.inverter_controller import InverterController, make_law_by_name
from ev_controllers.params import SPEED_CONTROLLERS
from ev_plant.host import PlantHost
from ev_plant.layout import VX
from ev_plant.plant import PlantError
from ev_rig.compose.runner import _raise_stop, run
from ev_rig.compose.scenario import Scenario, resolve
from ev_rig.compose.tick import (
    PLANT_NOT_FINITE,
    SPEED_ERROR,
    TICK_FRAME_SOURCES,
    CompiledTick,
    TickFrames,
    unsupported,
)

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'
LOSS_MIN = ':'.join(str(CONFIG / f) for f in ('controllers.yaml',
                                             'controllers_loss_min_flux.yaml'))


class PythonOnly:
    """A plug-in's speed loop as the rig sees one: ``step`` alone, no compiled form."""

    def __init__(self, inner) -> None:
        self.step = inner.step


def _python_loops(monkeypatch) -> None:
    made = inverter_controller.make_speed_controller
    monkeypatch.setattr(inverter_controller, 'make_speed_controller',
                        lambda p, tc_s: PythonOnly(made(p, tc_s)))


def _three(tmp_path, monkeypatch, scenario: Scenario) -> list[bytes]:
    """The bag of ``scenario`` with a vehicle period per call, a tick per call, and the
    controllers in Python (each in its own folder: the rosbag2 record names the file)."""
    r = resolve(scenario)
    out = []
    for way in ('period', 'tick', 'python'):
        bag = tmp_path / way / 'run.mcap'
        bag.parent.mkdir()
        with monkeypatch.context() as mp:
            if way == 'python':
                _python_loops(mp)
            res = run(r, bag, progress=False,
                      on_tick=(lambda k: None) if way == 'tick' else None)
        assert not res.interrupted and res.ticks == r.n_ticks
        out.append(bag.read_bytes())
    return out


@pytest.mark.parametrize('mechanics,torque,speed,duration_s,files', [
    ('motor_only', 'dtc', 'pi', 0.3, None),
    ('motor_only', 'dtfc', 'ann', 0.3, None),
    ('vehicle', 'dtnc', 'fl', 0.3, None),
    # the loss-minimising flux: parked, magnetised, then the flux follows the load
    ('vehicle', 'dtc', 'pi', 1.5, LOSS_MIN),
    # through the 70 -> 50 km/h step at 4 s, with friction brakes (controllers.yaml has none in
    # motor_only): the speed loop asks for more braking than the motors' 150 N m, and the
    # brakes take the rest (asserted below)
    ('motor_only', 'dtc', 'pi', 4.3, 'brakes'),
])
def test_the_three_ways_of_calling_the_tick_write_one_bag(tmp_path, monkeypatch, mechanics,
                                                          torque, speed, duration_s, files):
    if files == 'brakes':
        overlay = tmp_path / 'brakes.yaml'
        overlay.write_text('/**/inverter_controller:\n  ros__parameters:\n    friction_brake:\n'
                           '      torque_limit_n_m: 500.0\n')
        files = f'{CONFIG / "controllers.yaml"}:{overlay}'
    period, tick, python = _three(tmp_path, monkeypatch, Scenario(
        mechanics=mechanics, torque_controller=torque, speed_controller=speed,
        duration_s=duration_s, recording='full', controllers_file=files))
    assert period == tick
    assert period == python
    bag = read_bag(tmp_path / 'period' / 'run.mcap')
    commands = np.array([decode_joint_state(data)[3] for _t, data in
                         bag.topic('/inverter/left/command')])
    if duration_s > 4.0:
        # the command's last channel: the rear wheel's brake torque
        assert commands[:, -1].max() > 0.0, 'the friction brakes never engaged'
    if files == LOSS_MIN:
        # the flux reference (channel 2): parked at 0, the floor while magnetising, then the
        # rate-limited climb to the rated flux that the launch's full torque needs
        flux = commands[:, 2]
        assert flux.min() == 0.0 and 0.45 in flux and flux.max() == 0.95
        assert len(np.unique(flux)) > 20


def test_the_compiled_tick_frames_are_the_packers_bytes():
    """ev_rig.compose.tick.TickFrames (compiled) writes what the runner's generated struct packer
    writes for the same tick: sequence numbers, times, stamps across a second boundary, and
    float64 values of every kind (negative, subnormal, inf, nan)."""
    lay_cmd = messages.command_encoder('dtc', ('a', 'b', 'c', 'd')).layout
    lay_w = messages.wheels_encoder().layout
    heads = [[('BQH', (5, 22 + lay.size, cid), 0), ('I', None, 0), ('QQ', None, 2)]
             for cid, lay in ((1, lay_cmd), (2, lay_cmd), (3, lay_w))]
    pack = compile_packer([lay_cmd, lay_cmd, lay_w], heads)
    frames = TickFrames(BlockPacker([lay_cmd, lay_cmd, lay_w], heads), TICK_FRAME_SOURCES, 10)
    rng = np.random.default_rng(3)
    cmd_l, cmd_r = rng.normal(size=(10, 4)) * 1e3, rng.normal(size=(10, 4))
    cmd_r[0] = (-0.0, 5e-324, np.inf, np.nan)
    wheels = rng.normal(size=(10, 8)) * 100.0
    k0, tc_ns = 999_995, 1_000_000        # ticks 999 995 .. 1 000 004: t crosses 1000 s
    data, times = frames.fill(k0, tc_ns, cmd_l, cmd_r, wheels, 10)
    expected = b''
    for i in range(10):
        t_a, t_b = (k0 + i) * tc_ns, (k0 + i + 1) * tc_ns
        st_a, st_b = divmod(t_a, NS_PER_S), divmod(t_b, NS_PER_S)
        expected += pack(k0 + i + 1, (t_a, t_a), st_a, cmd_l[i].tolist(),
                         k0 + i + 1, (t_a, t_a), st_a, cmd_r[i].tolist(),
                         k0 + i + 2, (t_b, t_b), st_b, wheels[i, :4].tolist(),
                         wheels[i, 4:].tolist())
        assert tuple(times[i]) == (t_a, t_b)
    assert data == expected


def test_only_a_loop_without_a_compiled_form_runs_in_python(monkeypatch):
    """The rig's own speed loops and both flux strategies run inside the compiled tick; a
    loop with ``step`` alone is named, and runs in Python before each compiled tick."""
    for speed in SPEED_CONTROLLERS:
        for files in (None, LOSS_MIN):
            r = resolve(Scenario(speed_controller=speed, duration_s=0.01,
                                 controllers_file=files))
            controllers = {s: InverterController(r.controller, s, r.plant.sim.tc_s,
                                                 r.plant.sim.ts_s) for s in ('left', 'right')}
            assert unsupported(controllers) is None, (speed, files)
    _python_loops(monkeypatch)
    r = resolve(Scenario(duration_s=0.01))
    controllers = {s: InverterController(r.controller, s, r.plant.sim.tc_s, r.plant.sim.ts_s)
                   for s in ('left', 'right')}
    assert 'left inverter has no compiled form' in unsupported(controllers)


def _ready(law='dtc'):
    r = resolve(Scenario(duration_s=0.02, torque_controller=law))
    sim = r.plant.sim
    host = PlantHost(r.plant, lambda n: make_law_by_name(n, r.controller, sim.ts_s))
    controllers = {s: InverterController(r.controller, s, sim.tc_s, sim.ts_s)
                   for s in ('left', 'right')}
    host.prepare(law, [0.0] * 9, compile=False)
    return r, host, controllers


def test_where_the_compiled_tick_stops_the_python_loops_error_is_raised():
    """A state that is not finite, and a speed reference that is not: the compiled call stops
    before the tick and the runner raises what the components raise there (the plant's
    advance, the speed loop's step), word for word."""
    driver = [0.0] * 9
    # a non-finite state: the plant's own error, by the same time
    r, host, controllers = _ready()
    host.plant.state[VX] = np.inf
    expected = None
    try:
        for side in ('left', 'right'):
            host.set_law_command(side, 'dtc', controllers[side].tick(1.0, 0.0, 0.0))
        host.step(driver)
    except PlantError as exc:
        expected = str(exc)
    assert expected and 'non-finite' in expected
    r, host, controllers = _ready()
    host.plant.state[VX] = np.inf
    fast = CompiledTick(host, controllers, 10)
    refs = {'left': (1.0, 0.0), 'right': (1.0, 0.0)}
    fast.start_period(driver, refs['left'], refs['right'], 0, 1_000_000)
    status, done = fast.advance(0, 10)
    assert (status, done) == (PLANT_NOT_FINITE, 0)
    with pytest.raises(PlantError) as err:
        _raise_stop(fast, controllers, status, refs, 0)
    assert str(err.value) == expected
    # a non-finite speed reference on the right: the PI names it
    r, host, controllers = _ready()
    fast = CompiledTick(host, controllers, 10)
    refs = {'left': (1.0, 0.0), 'right': (float('nan'), 0.0)}
    fast.start_period(driver, refs['left'], refs['right'], 0, 1_000_000)
    status, done = fast.advance(0, 10)
    assert (status, done, fast.stopped_side()) == (SPEED_ERROR, 0, 'right')
    with pytest.raises(ValueError, match='speed PI: non-finite speed error from reference nan'):
        _raise_stop(fast, controllers, status, refs, 0)

"""The composed runner's compiled tick (ev_rig.tick) against the tick-by-tick Python loop it
replaces: the same bag, byte for byte, for every torque and speed controller in both mechanics
(friction braking included); the same errors where a run cannot go on; the compiled speed loops
against their Python twins; and the cases it declines, which run in Python."""
from pathlib import Path

import numpy as np
import pytest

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
from ev_rig.runner import _raise_stop, run
from ev_rig.scenario import Scenario, resolve
from ev_rig.tick import (
    PLANT_NOT_FINITE,
    SPEED_ERROR,
    TICK_FRAME_SOURCES,
    CompiledTick,
    TickFrames,
    unsupported,
)

CONFIG = Path(__file__).resolve().parents[2] / 'ros2_ws' / 'config'


def _both(tmp_path, scenario: Scenario) -> tuple[bytes, bytes]:
    """The bag of ``scenario`` from the Python loop and from the compiled tick (each in its
    own folder: the rosbag2 record names the file)."""
    r = resolve(scenario)
    out = []
    for compiled in (False, True):
        bag = tmp_path / str(compiled) / 'run.mcap'
        bag.parent.mkdir()
        res = run(r, bag, progress=False, compiled=compiled)
        assert not res.interrupted and res.ticks == r.n_ticks
        out.append(bag.read_bytes())
    return out[0], out[1]


@pytest.mark.parametrize('mechanics,torque,speed,duration_s', [
    ('motor_only', 'dtc', 'pi', 0.3),
    ('motor_only', 'dtfc', 'ann', 0.3),
    ('vehicle', 'dtnc', 'fl', 0.3),
    # through the 70 -> 50 km/h step at 4 s, with friction brakes (controllers.yaml has none in
    # motor_only): the speed loop asks for more braking than the motors' 150 N m, and the
    # brakes take the rest (asserted below)
    ('motor_only', 'dtc', 'pi', 4.3),
])
def test_the_compiled_tick_writes_the_python_loops_bag(tmp_path, mechanics, torque, speed,
                                                       duration_s):
    files = None
    if duration_s > 4.0:
        overlay = tmp_path / 'brakes.yaml'
        overlay.write_text('/**/inverter_controller:\n  ros__parameters:\n    friction_brake:\n'
                           '      torque_limit_n_m: 500.0\n')
        files = f'{CONFIG / "controllers.yaml"}:{overlay}'
    python, compiled = _both(tmp_path, Scenario(
        mechanics=mechanics, torque_controller=torque, speed_controller=speed,
        duration_s=duration_s, recording='full', controllers_file=files))
    assert python == compiled
    if files is not None:
        bag = read_bag(tmp_path / 'True' / 'run.mcap')
        # the command's last channel: the rear wheel's brake torque
        brakes = [decode_joint_state(data)[3][-1] for _t, data in
                  bag.topic('/inverter/left/command')]
        assert max(brakes) > 0.0, 'the friction brakes never engaged'


def test_the_compiled_tick_frames_are_the_packers_bytes():
    """ev_rig.tick.TickFrames (compiled) writes what the runner's generated struct packer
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


def test_every_shipped_speed_controller_and_the_rated_flux_run_compiled():
    """The rig's own speed loops all have a compiled form; the loss-minimising flux strategy
    and a loop without one are declined, with the reason (they run tick by tick)."""
    for speed in SPEED_CONTROLLERS:
        r = resolve(Scenario(speed_controller=speed, duration_s=0.01))
        controllers = {s: InverterController(r.controller, s, r.plant.sim.tc_s,
                                             r.plant.sim.ts_s) for s in ('left', 'right')}
        assert unsupported(controllers) is None, speed
    r = resolve(Scenario(duration_s=0.01, controllers_file=':'.join(
        str(CONFIG / f) for f in ('controllers.yaml', 'controllers_loss_min_flux.yaml'))))
    controllers = {s: InverterController(r.controller, s, r.plant.sim.tc_s, r.plant.sim.ts_s)
                   for s in ('left', 'right')}
    assert 'loss_minimising flux strategy runs in Python' in unsupported(controllers)
    controllers['left'].flux = None
    controllers['right'].flux = None

    class PythonOnly:           # a user's loop with step() alone
        def step(self, omega_ref, omega):
            return 0.0
    controllers['left'].speed_loop = PythonOnly()
    assert 'left inverter has no compiled form' in unsupported(controllers)


@pytest.mark.parametrize('speed', SPEED_CONTROLLERS)
def test_a_compiled_speed_loop_gives_its_python_twins_torques(speed):
    """From the same state, over a sequence of errors that saturates both ways and crosses
    zero, the compiled step returns exactly (==) what step() returns."""
    r = resolve(Scenario(speed_controller=speed, duration_s=0.01))
    py = InverterController(r.controller, 'left', r.plant.sim.tc_s, r.plant.sim.ts_s).speed_loop
    fast = py.compiled()
    rng = np.random.default_rng(7)
    refs = np.concatenate([np.full(50, 60.0), np.full(50, -60.0), rng.normal(20, 30, 400)])
    omega = 20.0
    for ref in refs:
        a = py.step(float(ref), omega)
        b = fast.fn(fast.state, fast.params, fast.table, float(ref), omega)
        assert a == b
        omega += 0.02 * (a - 5.0)
    assert np.isnan(fast.fn(fast.state, fast.params, fast.table, float('nan'), omega))


def _ready(law='dtc'):
    r = resolve(Scenario(duration_s=0.02, torque_controller=law))
    sim = r.plant.sim
    host = PlantHost(r.plant, lambda n: make_law_by_name(n, r.controller, sim.ts_s))
    controllers = {s: InverterController(r.controller, s, sim.tc_s, sim.ts_s)
                   for s in ('left', 'right')}
    host.prepare(law, [0.0] * 8, compile=False)
    return r, host, controllers


def test_where_the_compiled_tick_stops_the_python_loops_error_is_raised():
    """A state that is not finite, and a speed reference that is not: the compiled call stops
    before the tick and the runner raises what the Python loop raises there, word for word."""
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
    status, done = fast.advance(10, driver, refs['left'], refs['right'], 0, 1_000_000)
    assert (status, done) == (PLANT_NOT_FINITE, 0)
    with pytest.raises(PlantError) as err:
        _raise_stop(fast, controllers, status, refs, 0)
    assert str(err.value) == expected
    # a non-finite speed reference on the right: the PI names it
    r, host, controllers = _ready()
    fast = CompiledTick(host, controllers, 10)
    refs = {'left': (1.0, 0.0), 'right': (float('nan'), 0.0)}
    status, done = fast.advance(10, driver, refs['left'], refs['right'], 0, 1_000_000)
    assert (status, done, fast.stopped_side()) == (SPEED_ERROR, 0, 'right')
    with pytest.raises(ValueError, match='speed PI: non-finite speed error from reference nan'):
        _raise_stop(fast, controllers, status, refs, 0)

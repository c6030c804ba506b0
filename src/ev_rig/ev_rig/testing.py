"""SIL tests of your own controllers: run a scenario through the composed runner or the node
graph with a chosen (or plug-in) controller and get back the bag, its metrics and its topics.

    from ev_rig.testing import run_sil

    def test_the_law_keeps_the_speed(tmp_path):
        r = run_sil(tmp_path, torque_controller='dtc', duration_s=1.0)
        assert all(m.steady_state_error_percent < 1.0 for m in r.metrics.motors)

With the rig installed, pytest also has this module's fixtures and hooks (it is a pytest
plug-in, entry point ``pytest11``):

- ``sil(**fields)``: :func:`run_sil` into the test's own tmp_path;
- ``sil_shared(**fields)``: the same, run once per pytest session for equal arguments, so
  several tests check one graph start (:func:`shared_runs`);
- DDS kept on this machine with a domain per pytest-xdist worker (:func:`isolate_dds`).

``fields`` are the scenario's (ev_rig.compose.scenario.Scenario: route, mechanics, duration_s,
torque_controller, speed_controller, master_strategy, plant_params_file, controllers_file,
controller_overlays, recording, sample_windows_s); ``scenario`` starts from a scenario file or
a shipped name (:func:`shipped_scenarios` for a parametrisation over them). ``controllers_file``
and ``plant_params_file`` replace the rig's files; ``controller_overlays`` and
``plant_overlay`` layer your files over them. A graph run that fails
raises :class:`SilRunError` with the exit codes and the failed nodes' log tails, unless the test
injects faults (``faults``: :class:`InjectedFault`) and so expects one.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Mapping

import pytest

from ev_common.node_process import InjectedFault

THROUGH = ('composed', 'graph')
EXCHANGES = ('tick', 'switching')
__all__ = ['EXCHANGES', 'THROUGH', 'InjectedFault', 'SilRun', 'SilRunError',
           'assert_same_run', 'isolate_dds', 'recorded_messages', 'run_sil', 'shared_runs',
           'shipped_scenarios']


class SilRunError(RuntimeError):
    """A SIL run did not finish, or its recording is incomplete."""


@dataclasses.dataclass(frozen=True)
class SilRun:
    """One finished run: its bag, its metrics (ev_rig.analysis.data.RunMetrics, as the analysis'
    JSON) and data (ev_rig.analysis.data.RunData, the arrays the metrics are computed from;
    both None for a run with faults whose recording is incomplete)."""

    bag: Path
    metrics: Any
    data: Any
    through: str
    #: every node's exit code (graph runs; empty for the composed runner)
    exit_codes: Mapping[str, int]
    #: the graph's node logs (one ``<node>.log`` each); None for the composed runner
    logs: Path | None = None

    def topic(self, name: str):
        """One recorded topic as arrays (ev_rig.analysis.data.TopicArrays): stamps, channel
        names and a (rows, channels) array per field, e.g.
        ``r.topic('/plant/wheels').channel('fl', 'velocity')``."""
        from ev_rig.analysis.metrics import topic_arrays
        return topic_arrays(self.bag, name)


def run_sil(out_dir: str | Path, *, through: str = 'composed',
            scenario: str | Path | None = None, exchange: str = 'tick',
            faults: tuple[InjectedFault, ...] = (), plant_overlay: str | None = None,
            **fields) -> SilRun:
    """Run one scenario and analyse its bag (``<out_dir>/<through>.mcap``).

    ``plant_overlay``: plant parameter files (``os.pathsep``-separated) layered over the plant
    files in force (the scenario's, or the rig's plant.yaml), as ``--plant-overlay`` does;
    ``controller_overlays`` (a scenario field) does the same for the controller files.

    ``exchange`` (graph only): ``tick``, the plant runs the law on the commands' parameters,
    or ``switching``, the controller nodes run it on each switching period's measurement.
    ``faults`` (graph only): at most one per node, each carried out by its node at a
    simulated time; the run then returns whatever the nodes exit with (a fault that stops the
    run leaves an incomplete bag: metrics and data None, its topics still readable)."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.scenario import Scenario, load_scenario, resolve
    if through not in THROUGH:
        raise ValueError(f'through must be one of {THROUGH}, got {through!r}')
    if exchange not in EXCHANGES:
        raise ValueError(f'exchange must be one of {EXCHANGES}, got {exchange!r}')
    if through == 'composed' and (exchange != 'tick' or faults):
        raise ValueError('exchange and faults need through="graph": the composed runner has '
                         'no nodes to exchange with or to fault')
    faults = tuple(faults)
    if not all(isinstance(f, InjectedFault) for f in faults):
        raise ValueError(f'faults must be InjectedFault values, got {faults!r}')
    base = load_scenario(scenario) if scenario is not None else Scenario()
    s = base.replace(**fields).with_plant_overlay(plant_overlay)
    r = resolve(s)                      # named errors before anything runs
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / f'{through}.mcap'
    codes: dict[str, int] = {}
    logs = None
    if through == 'composed':
        from ev_rig.compose.runner import run
        run(r, bag, progress=False)
    else:
        from ev_rig.graph.launcher import run_scenario
        logs = out / f'{through}.logs'
        codes = run_scenario(s, bag, logs, exchange=exchange, faults=faults)
        failed = {n: c for n, c in codes.items() if c != 0}
        if failed and not faults:
            tails = '\n'.join(f'--- {n} (exit {c}):\n' + '\n'.join(
                (logs / f'{n}.log').read_text(errors='replace').splitlines()[-6:])
                for n, c in failed.items())
            raise SilRunError(f'graph run failed: exit codes {codes}; logs in {logs}\n{tails}')
    metrics = data = None
    if not faults or _complete(bag):
        metrics, data = analyze(bag)
    return SilRun(bag, metrics, data, through, codes, logs)


def _complete(bag: Path) -> bool:
    from ev_common.bag import read_metadata, recording_problems
    return bag.is_file() and not recording_problems(read_metadata(bag))


def shipped_scenarios() -> list[str]:
    """The names of the scenarios the rig ships (ros2_ws/config/scenarios), for
    ``@pytest.mark.parametrize('scenario', shipped_scenarios())`` and ``run_sil(scenario=)``."""
    from ev_rig.compose.scenario import available_scenarios
    return available_scenarios()


def assert_same_run(graph_bag: str | Path, composed_bag: str | Path) -> dict:
    """The graph's bag holds, topic by topic and message by message, the composed runner's
    messages and metadata (the run's, without the rosbag2 record, which names the bag's own
    file) and channel metadata; the graph may also have answered the plant's final state
    (inputs stamped t_N), which the runner never asks. Returns the graph's messages per topic
    (stamp order: (log time ns, bytes))."""
    g, g_meta = recorded_messages(Path(graph_bag))
    c, c_meta = recorded_messages(Path(composed_bag))
    assert g.keys() == c.keys(), (sorted(g), sorted(c))
    assert g_meta == c_meta
    assert _channel_metadata(Path(graph_bag)) == _channel_metadata(Path(composed_bag))
    for topic in c:
        assert g[topic][:len(c[topic])] == c[topic], topic
        assert len(g[topic]) - len(c[topic]) in (0, 1), topic
    return g


def recorded_messages(path: str | Path) -> tuple[dict[str, list[tuple[int, bytes]]], dict]:
    """A bag's messages per topic, in stamp order ((log time ns, CDR bytes)), and the run's
    metadata (without the rosbag2 record, which names the bag's own file and counts its
    messages); ev_common.cdr decodes the bytes, :meth:`SilRun.topic` a whole topic."""
    from ev_common import rosbag2
    from ev_common.bag import read_bag
    bag = read_bag(path)
    meta = {k: v for k, v in bag.metadata.items() if k != rosbag2.RECORD_NAME}
    return {t: sorted(m) for t, m in bag.messages.items()}, meta


def _channel_metadata(path: Path) -> dict[str, dict[str, str]]:
    """Per topic the metadata of its channel (offered QoS, type hash)."""
    from mcap.reader import make_reader
    with path.open('rb') as f:
        return {c.topic: dict(c.metadata) for c in make_reader(f).get_summary().channels.values()}


def isolate_dds() -> int:
    """DDS stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), and each
    pytest-xdist worker gets a domain of its own: (base + worker index + 1) mod 100 + 1, base
    the ROS_DOMAIN_ID the session started with (20 if none). Called by the plug-in when pytest
    starts, and in each worker; returns the domain. The graph launcher leases a free domain
    for each run on top (ev_common.domain), so runs of one worker do not meet either."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    base = int(os.environ.setdefault('RIG_TEST_DOMAIN_BASE',
                                     os.environ.get('ROS_DOMAIN_ID', '20')))
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').lstrip('gw') or 0)
    domain = (base + worker + 1) % 100 + 1
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    return domain


def pytest_configure(config) -> None:
    isolate_dds()


@pytest.fixture
def sil(tmp_path):
    """``sil(**kwargs)``: :func:`run_sil` into this test's tmp_path (one folder per call)."""
    calls = iter(range(1_000_000))

    def run(**kwargs) -> SilRun:
        return run_sil(tmp_path / f'sil{next(calls)}', **kwargs)
    return run


def shared_runs(root: Path):
    """``run(**kwargs)``: :func:`run_sil` into a folder under ``root``, once for equal
    arguments: later calls return the first call's run (a failed run raises again)."""
    runs: dict[str, SilRun | BaseException] = {}

    def run(**kwargs) -> SilRun:
        key = repr(sorted(kwargs.items()))
        if key not in runs:
            try:
                runs[key] = run_sil(root / f'run{len(runs)}', **kwargs)
            except Exception as exc:        # every later test of that run sees the same error
                runs[key] = exc
        got = runs[key]
        if isinstance(got, BaseException):
            raise got
        return got
    return run


@pytest.fixture(scope='session')
def sil_shared(tmp_path_factory):
    """``sil_shared(**kwargs)``: :func:`run_sil` once per session for equal arguments
    (:func:`shared_runs`), so each test of one graph run checks one thing and the graph starts
    once. Tests must not change the returned run's files."""
    return shared_runs(tmp_path_factory.mktemp('sil_shared'))

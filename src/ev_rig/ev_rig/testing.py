"""SIL tests of your own controllers: run a scenario through the composed runner or the node
graph with a chosen (or plug-in) controller and get back the bag and its metrics.

    from ev_rig.testing import run_sil

    def test_my_law_keeps_the_torque_in_band(tmp_path):
        r = run_sil(tmp_path, torque_controller='my_law', duration_s=2.0)
        assert r.metrics.motors[0].torque_outside_band_fraction < 0.05

With the rig installed, pytest also has the fixture ``sil`` (this module is a pytest plug-in,
entry point ``pytest11``): ``sil(**fields)`` is ``run_sil`` into the test's own tmp_path::

    def test_through_the_graph(sil):
        r = sil(through='graph', torque_controller='my_law', duration_s=0.5)
        assert r.exit_codes['plant'] == 0

``fields`` are the scenario's (ev_rig.compose.scenario.Scenario: route, mechanics, duration_s,
torque_controller, speed_controller, master_strategy, plant_params_file, controllers_file,
recording, sample_windows_s); ``scenario`` starts from a scenario file or a shipped name. A
graph run that fails raises :class:`SilRunError` with the exit codes and the failed nodes'
log tails. DDS stays on this machine (scripts/env.sh; set ROS_DOMAIN_ID per test worker, as
the rig's own tests/conftest.py does).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

import pytest

THROUGH = ('composed', 'graph')


class SilRunError(RuntimeError):
    """A SIL run did not finish, or its recording is incomplete."""


@dataclasses.dataclass(frozen=True)
class SilRun:
    """One finished run: its bag, its metrics (ev_rig.analysis.data.RunMetrics, as the analysis'
    JSON) and data (ev_rig.analysis.data.RunData, the arrays the metrics are computed from)."""

    bag: Path
    metrics: Any
    data: Any
    through: str
    #: every node's exit code (graph runs; empty for the composed runner)
    exit_codes: Mapping[str, int]


def run_sil(out_dir: str | Path, *, through: str = 'composed',
            scenario: str | Path | None = None, **fields) -> SilRun:
    """Run one scenario and analyse its bag (``<out_dir>/<through>.mcap``)."""
    from ev_rig.analysis.metrics import analyze
    from ev_rig.compose.scenario import Scenario, load_scenario, resolve
    if through not in THROUGH:
        raise ValueError(f'through must be one of {THROUGH}, got {through!r}')
    base = load_scenario(scenario) if scenario is not None else Scenario()
    s = base.replace(**fields)
    r = resolve(s)                      # named errors before anything runs
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag = out / f'{through}.mcap'
    codes: dict[str, int] = {}
    if through == 'composed':
        from ev_rig.compose.runner import run
        run(r, bag, progress=False)
    else:
        from ev_rig.graph.launcher import run_graph
        logs = out / f'{through}.logs'
        codes = run_graph(s.route, s.mechanics, r.duration_s, bag, logs, s.plant_params_file,
                          s.controllers_file, torque_controller=s.torque_controller,
                          speed_controller=s.speed_controller, recording=s.recording,
                          sample_windows_s=s.sample_windows_s,
                          master_strategy=s.master_strategy, name=s.name,
                          description=s.description)
        failed = {n: c for n, c in codes.items() if c != 0}
        if failed:
            tails = '\n'.join(f'--- {n} (exit {c}):\n' + '\n'.join(
                (logs / f'{n}.log').read_text(errors='replace').splitlines()[-6:])
                for n, c in failed.items())
            raise SilRunError(f'graph run failed: exit codes {codes}; logs in {logs}\n{tails}')
    metrics, data = analyze(bag)
    return SilRun(bag, metrics, data, through, codes)


@pytest.fixture
def sil(tmp_path):
    """``sil(**fields)``: :func:`run_sil` into this test's tmp_path (one folder per call)."""
    calls = iter(range(1_000_000))

    def run(**fields) -> SilRun:
        return run_sil(tmp_path / f'sil{next(calls)}', **fields)
    return run

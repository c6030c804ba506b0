"""Runs of the paper route shared by the ev_rig tests (each is run once per session)."""
import pytest

from ev_rig.analysis.metrics import analyze
from ev_rig.compose.runner import run
from ev_rig.compose.scenario import Scenario, resolve


def _run(tmp_path_factory, name: str, **scenario):
    path = tmp_path_factory.mktemp(name) / f'{name}.mcap'
    result = run(resolve(Scenario(**scenario)), path, progress=False)
    metrics, data = analyze(path)
    return result, metrics, data


@pytest.fixture(scope='session')
def paper_motor_only(tmp_path_factory):
    return _run(tmp_path_factory, 'paper_motor_only', mechanics='motor_only')


@pytest.fixture(scope='session')
def paper_vehicle(tmp_path_factory):
    return _run(tmp_path_factory, 'paper_vehicle', mechanics='vehicle')

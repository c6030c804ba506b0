"""The Docker files: the compose file parses with ``docker compose config`` where the tool
exists (skipped with the reason where it does not), and its services are the graph's nodes as
the launcher starts them, each with a node script that exists, on one network and IPC
namespace (DDS on loopback, Fast DDS's shared memory)."""
import re
import shlex
import subprocess
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
COMPOSE = ROOT / 'docker' / 'compose.yaml'


def _compose_available() -> str:
    """'' if ``docker compose`` runs here, else why not."""
    try:
        p = subprocess.run(['docker', 'compose', 'version'], capture_output=True, text=True,
                           timeout=30)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f'docker is not usable here: {exc}'
    return '' if p.returncode == 0 else \
        f'docker compose is not installed here ({(p.stderr or p.stdout).strip()[:80]})'


def test_docker_compose_config_parses_the_file():
    why = _compose_available()
    if why:
        pytest.skip(why)
    p = subprocess.run(['docker', 'compose', '-f', str(COMPOSE), 'config', '--quiet'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr


def test_the_services_are_the_graphs_nodes_and_their_scripts_exist():
    from ev_rig.graph.launcher import NODE_LOGS
    doc = yaml.safe_load(COMPOSE.read_text())
    services = doc['services']
    assert set(services) == set(NODE_LOGS)
    for name, s in services.items():
        assert s.get('network_mode') == 'host' and s.get('ipc') == 'host', name
        script = s['command'][1]
        assert (ROOT / script).is_file(), (name, script)
    assert set(services['plant']['depends_on']) == set(NODE_LOGS) - {'plant'}
    # the recorder checks a run of the plant's length
    durations = {n: re.search(r'duration_s:=([\d.]+)', ' '.join(services[n]['command']))
                 for n in ('plant', 'recorder')}
    assert durations['plant'].group(1) == durations['recorder'].group(1)


def test_the_dockerfile_copies_what_exists_and_runs_the_setup():
    text = (ROOT / 'docker' / 'Dockerfile').read_text()
    for line in text.splitlines():
        if line.startswith('COPY '):
            for src in shlex.split(line)[1:-1]:
                assert (ROOT / src).exists(), src
    assert 'bash scripts/setup.sh' in text
    # the image holds what the README's commands use: the example package and the docs
    copied = ' '.join(x for x in text.splitlines() if x.startswith('COPY '))
    for folder in ('src/', 'ros2_ws/', 'scripts/', 'examples/', 'docs/'):
        assert f' {folder} ' in copied + ' ', folder

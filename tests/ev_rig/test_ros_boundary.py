"""The ROS boundary: rclpy is imported only by the node modules and ev_common.ros (their
helpers), so the composed runner, the studies and the analysis run where ROS is not."""
import ast
import subprocess
import sys
from pathlib import Path

#: Everything a study or an analysis imports (a fresh interpreter: nothing imported before).
ROS_FREE = ('ev_rig.compose.runner', 'ev_rig.compose.run', 'ev_rig.compose.tick',
            'ev_rig.studies.sweep', 'ev_rig.studies.reports', 'ev_rig.studies.train',
            'ev_rig.analysis.metrics', 'ev_rig.analysis.report', 'ev_rig.analysis.plots',
            'ev_rig.graph.launcher', 'ev_rig.graph.live', 'ev_rig.results', 'ev_rig.testing',
            'ev_rig.run', 'ev_rig.sweep', 'ev_rig.vmsc', 'ev_plant.host',
            'ev_controllers.inverter_controller', 'ev_controllers.fmu', 'ev_driver.driver')
SRC = Path(__file__).resolve().parents[2] / 'src'


def test_the_runner_studies_and_analysis_do_not_import_rclpy():
    code = ('import importlib, sys\n'
            f'for m in {ROS_FREE!r}:\n'
            '    importlib.import_module(m)\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_parser",'
            ' "rmw")))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == '[]', out


def test_the_node_modules_do_import_rclpy():
    """The check above can fail: a node module pulls rclpy in."""
    code = ('import sys\nimport ev_rig.graph.recorder_node\n'
            'print("rclpy" in sys.modules)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == 'True'


def test_only_node_modules_and_the_adapter_name_rclpy():
    """No module of the rig's packages but a node module (``*_node.py``) and the one ROS
    adapter (ev_common/ros.py) imports rclpy, at its top or inside a function."""
    importers = []
    for path in sorted(SRC.glob('*/*/**/*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ''] if isinstance(node, ast.ImportFrom) else []
            if any(n.split('.')[0] == 'rclpy' for n in names):
                importers.append(path.relative_to(SRC).as_posix())
                break
    assert importers, 'the scan found no module at all that imports rclpy'
    stray = [p for p in importers
             if not p.endswith('_node.py') and p != 'ev_common/ev_common/ros.py']
    assert not stray, stray

"""The ROS boundary: rclpy is imported only by the node modules and ev_common.ros (their
helpers), so the composed runner, the studies and the analysis run where ROS is not."""
import subprocess
import sys

#: Everything a study or an analysis imports (a fresh interpreter: nothing imported before).
ROS_FREE = ('ev_rig.runner', 'ev_rig.run', 'ev_rig.tick', 'ev_rig.sweep', 'ev_rig.analysis',
            'ev_rig.analyze', 'ev_rig.compare', 'ev_rig.wltp', 'ev_rig.vmsc', 'ev_rig.train',
            'ev_rig.results', 'ev_rig.testing', 'ev_plant.host',
            'ev_controllers.inverter_controller', 'ev_driver.driver')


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
    code = ('import sys\nimport ev_rig.recorder_node\n'
            'print("rclpy" in sys.modules)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == 'True'

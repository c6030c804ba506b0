# The paper's comparison (Table 3, Figs 11-14) as a sweep: python -m ev_rig.sweep
# ros2_ws/config/sweeps/compare.yaml, or python -m ev_rig.compare, which writes and runs this
# file (a test checks they agree). 9 runs of the 20 s paper route in motor_only mechanics, the
# bags kept (the plots read them); the study's table.md, compare.json and plots besides the
# sweep's table. About 60 s on 2 cores.
name: compare
base:
  route: paper_route
  mechanics: motor_only
axes:
  torque_controller:
  - dtc
  - dtfc
  - dtnc
  speed_controller:
  - pi
  - fl
  - ann
record: scenario
report: compare

# The WLTP study (paper Figs 13-15) as a sweep: python -m ev_rig.sweep
# ros2_ws/config/sweeps/wltp.yaml, or python -m ev_rig.wltp, which writes and runs this file
# (a test checks they agree). The paper's three strategies on WLTC class 3b in vehicle
# mechanics and on the 20 s paper route in motor_only mechanics; no bag kept; the study's
# wltp.md, wltp.json and wltp_energy.png besides the sweep's table. About 4.5 min on 2 cores.
name: wltp
base: {}
axes:
  strategy:
  - torque_controller: dtc
    speed_controller: pi
  - torque_controller: dtfc
    speed_controller: fl
  - torque_controller: dtnc
    speed_controller: ann
  leg:
  - route: wltc_class3b
    mechanics: vehicle
  - route: paper_route
    mechanics: motor_only
record: none
report: wltp

# The switching period study with a one-period sample delay (python -m ev_rig.sweep
# ros2_ws/config/sweeps/ts_study_delay.yaml, about 3 minutes on 2 cores): ts_study.yaml's grid
# with each law acting on the samples of the period before the one it switches in, a DSP's
# computation delay (controllers_sample_delay.yaml). docs/results/sweeps.md sets the two side
# by side.
name: ts_study_delay
base:
  route: paper_route
  mechanics: motor_only
  duration_s: 4.0
  recording: windows
  sample_windows_s: [[3.0, 3.1]]
  controller_overlays: ros2_ws/config/controllers_sample_delay.yaml
axes:
  torque_controller: [dtc, dtfc, dtnc]
  plant.sim:
    - {ts_s: 1.0e-6, h_s: 1.0e-6}
    - {ts_s: 2.0e-6, h_s: 2.0e-6}
    - {ts_s: 5.0e-6, h_s: 5.0e-6}
    - {ts_s: 1.0e-5, h_s: 1.0e-5}
    - {ts_s: 2.5e-5, h_s: 2.5e-5}
    - {ts_s: 5.0e-5, h_s: 5.0e-5}
    - {ts_s: 1.0e-4, h_s: 1.0e-4}
record: none

# The switching period study (python -m ev_rig.sweep ros2_ws/config/sweeps/ts_study.yaml, about
# 3 minutes on 2 cores): Ts from 1 to 100 us against the three torque controllers, on the first
# 4 s of the paper route (the start to 70 km/h, then the held speed), the ripple and the band
# measured over the switching periods of 3.0-3.1 s (the windows recording profile: at 1 us a
# whole second of periods would hold 10^6 sample rows). The integration substep follows the
# period (h = Ts: one RK4 step per period, as plant.yaml). Which Ts does the paper's +/-0.5 N m
# band need? README, "Sweeps".
name: ts_study
base:
  route: paper_route
  mechanics: motor_only
  duration_s: 4.0
  recording: windows
  sample_windows_s: [[3.0, 3.1]]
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

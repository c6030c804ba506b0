# The robustness study (python -m ev_rig.sweep ros2_ws/config/sweeps/robustness.yaml, about
# 4 minutes on 2 cores): the three control strategies of the paper on the first 120 s of WLTC
# class 3b (its Low phase up to the first stop after 120 s) in vehicle mechanics, with the
# vehicle's mass +/-15 % and every motor's rotor resistance +/-30 % (a cold and a hot cage; the
# controllers keep their nominal model). The GTR 15 tolerance, the energy and the ripple per run.
name: robustness
base:
  route: wltc_class3b
  mechanics: vehicle
  duration_s: 120.0
  recording: windows
  sample_windows_s: [[60.0, 61.0]]
axes:
  strategy:
    - {torque_controller: dtc, speed_controller: pi}
    - {torque_controller: dtfc, speed_controller: fl}
    - {torque_controller: dtnc, speed_controller: ann}
  plant.vehicle.mass_kg: [1309.0, 1540.0, 1771.0]
  plant.motor.r_r_ohm: [0.15435, 0.2205, 0.28665]
record: none
plots:
  - {x: plant.vehicle.mass_kg, y: energy_net_j, by: strategy}
  - {x: plant.motor.r_r_ohm, y: vehicle_speed_error_max_km_per_h, by: strategy}

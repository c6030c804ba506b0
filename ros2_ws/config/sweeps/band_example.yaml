# An example sweep (python -m ev_rig.sweep ros2_ws/config/sweeps/band_example.yaml, ~1 min on
# 2 cores): the hysteresis band of the torque comparators against the three torque controllers,
# on the first 2 s of the paper route (its start and first step), with the rotor resistance of
# the rear-left motor as a third axis (a per-motor override: the cold and the hot motor of
# scenario a). docs/sweeps.md has the file's keys.
name: band_example
base:
  route: paper_route
  mechanics: motor_only
  duration_s: 2.0
axes:
  torque_controller: [dtc, dtfc, dtnc]
  controller.dtc.torque_band_n_m: [0.5, 5.0]
  plant.wheels.rl.motor.r_r_ohm: [0.2205, 0.28665]
record: none
plots:
  - {x: controller.dtc.torque_band_n_m, y: energy_drawn_j, by: torque_controller}
  - {x: controller.dtc.torque_band_n_m, y: motors.fl.torque_ripple_rms_n_m, by: torque_controller}

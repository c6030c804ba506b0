# Duty cycles that heat a drive (python -m ev_rig.sweep ros2_ws/config/sweeps/duty_cycles.yaml,
# about 6 minutes on 2 cores): the paper's three control strategies in vehicle mechanics with
# the motors' temperature-dependent resistances (motor_thermal.plant.yaml) and the controllers'
# current limit with its derating by winding temperature (controllers_current_limit.yaml), on a
# 10 % grade at the torque limit for 60 s (with and without the resistances' feedback) and on
# WLTC class 3b. (wltc_class3b_x3, 5400 s, works as a leg too, but each run's scratch bag is
# ~20 GB uncompressed: give the sweep that much disk per worker.) docs/results/losses.md
# shows the table.
name: duty_cycles
base:
  mechanics: vehicle
  plant_params_file: ros2_ws/config/plant.yaml:ros2_ws/config/motor_thermal.plant.yaml
  controller_overlays: ros2_ws/config/controllers_current_limit.yaml
axes:
  strategy:
  - {torque_controller: dtc, speed_controller: pi}
  - {torque_controller: dtfc, speed_controller: fl}
  - {torque_controller: dtnc, speed_controller: ann}
  leg:
  - {route: hill_climb_10pct, label: hill climb}
  - {route: hill_climb_10pct, plant.motor_thermal.resistance_feedback: false,
     label: 'hill climb, R at 25 C'}
  - {route: wltc_class3b, label: WLTC 3b}
record: none
columns:
  - motors.fl.winding_temperature_peak_degc
  - motors.rl.winding_temperature_peak_degc
  - motors.rl.rotor_temperature_peak_degc
  - motors.rl.current_peak_a
  - motors.rl.torque_limited_s
  - motors.rl.derating_min
  - energy.copper_loss_j
  - energy_net_j
  - distance_m

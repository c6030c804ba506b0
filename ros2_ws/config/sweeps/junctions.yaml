# The power stage as hardware (python -m ev_rig.sweep ros2_ws/config/sweeps/junctions.yaml,
# about 5 minutes on 2 cores): the paper route's 3 x 3 of torque and speed controllers, in
# motor_only mechanics, on the datasheet part (inverter_losses.plant.yaml) with the junctions
# following the losses (junction_temperature.plant.yaml), the iron loss and a 2 us dead time,
# the estimator compensating it; once without and once with the controllers' current limit.
# The table: the hottest IGBT and diode junction of the run, the time any was above the
# junction limit, the energy, and the switching frequency. docs/results/losses.md shows it.
name: junctions
base:
  route: paper_route
  mechanics: motor_only
  plant_params_file: ros2_ws/config/plant.yaml:ros2_ws/config/iron_loss.plant.yaml:ros2_ws/config/inverter_losses.plant.yaml:ros2_ws/config/junction_temperature.plant.yaml:ros2_ws/config/dead_time.plant.yaml
  controller_overlays: ros2_ws/config/controllers_dead_time_compensation.yaml
  recording: ticks
axes:
  torque_controller: [dtc, dtfc, dtnc]
  speed_controller: [pi, fl, ann]
  limit:
  - {label: no limit}
  - {label: current limit, controller.dtc.current_limit_a: 100.0}
record: none
columns:
  - junctions_igbt_peak_degc
  - junctions_diode_peak_degc
  - junctions_above_limit_s
  - energy_drawn_j
  - commutations_per_s_mean

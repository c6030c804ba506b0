# The power stage as hardware on the WLTP cycle (python -m ev_rig.sweep
# ros2_ws/config/sweeps/wltc_junctions.yaml, about 10 minutes on 2 cores): WLTC class 3b in
# vehicle mechanics for the paper's three control strategies on the datasheet part
# (inverter_losses.plant.yaml) with its junctions following the losses
# (junction_temperature.plant.yaml), the iron loss, a 2 us dead time with the estimator's
# compensation, the inverters' protection (protection.plant.yaml, junction_protection.plant.yaml:
# 400 A per leg, 850 V, 150 C) and the controllers' current limit (without it the magnetising
# start trips both inverters). The table: the hottest IGBT and diode junction, the time any
# was above 125 C, the trips, the energy and the switching frequency. Each run's scratch bag
# is ~7 GB uncompressed. docs/results/losses.md shows it.
name: wltc_junctions
base:
  route: wltc_class3b
  mechanics: vehicle
  plant_params_file: ros2_ws/config/plant.yaml:ros2_ws/config/iron_loss.plant.yaml:ros2_ws/config/inverter_losses.plant.yaml:ros2_ws/config/junction_temperature.plant.yaml:ros2_ws/config/dead_time.plant.yaml:ros2_ws/config/protection.plant.yaml:ros2_ws/config/junction_protection.plant.yaml
  controller_overlays: ros2_ws/config/controllers_dead_time_compensation.yaml:ros2_ws/config/controllers_current_limit.yaml
  recording: ticks
axes:
  strategy:
  - {torque_controller: dtc, speed_controller: pi}
  - {torque_controller: dtfc, speed_controller: fl}
  - {torque_controller: dtnc, speed_controller: ann}
record: none
columns:
  - junctions_igbt_peak_degc
  - junctions_diode_peak_degc
  - junctions_above_limit_s
  - trips_count
  - first_trip
  - distance_m
  - energy_net_j
  - commutations_per_s_mean

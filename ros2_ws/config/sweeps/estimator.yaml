# The flux estimator study (python -m ev_rig.sweep ros2_ws/config/sweeps/estimator.yaml, about
# 17 min on 2 cores): WLTC class 3b in vehicle mechanics with every loss (iron loss, the
# inverters' conduction and switching), the paper's three strategies, five estimators of the
# DTC family: the voltage model alone (the paper's); with the device drops it knows (sign
# model, and ramping through zero below 5 A); blended with the current model (crossover
# 15 rad/s); blended and knowing the drops. Then the loss-minimising flux with the best of them.
# The table: the estimator's flux error against the plant's (rms over the magnetised, steady
# periods), GTR 15 excursions, the largest speed error and the energy (docs/controllers.md).
name: estimator
base:
  route: wltc_class3b
  mechanics: vehicle
  plant_params_file: ros2_ws/config/plant.yaml:ros2_ws/config/iron_loss.plant.yaml:ros2_ws/config/inverter_losses.plant.yaml
axes:
  strategy:
    - {torque_controller: dtc, speed_controller: pi}
    - {torque_controller: dtfc, speed_controller: fl}
    - {torque_controller: dtnc, speed_controller: ann}
  estimator:
    - {label: voltage model, controller.dtc.estimator_crossover_rad_per_s: 0.0}
    - {label: voltage model + drops (sign), controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml', controller.dtc.estimator_device_knee_a: 0.0}
    - {label: voltage model + drops (knee), controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml'}
    - {label: blended, controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_blended_estimator.yaml'}
    - {label: blended + drops (knee), controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml:ros2_ws/config/controllers_blended_estimator.yaml'}
runs:
  - {strategy: {torque_controller: dtc, speed_controller: pi}, estimator: {label: blended + drops (knee) + loss-minimising flux, controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml:ros2_ws/config/controllers_blended_estimator.yaml:ros2_ws/config/controllers_loss_min_flux.yaml'}}
  - {strategy: {torque_controller: dtfc, speed_controller: fl}, estimator: {label: blended + drops (knee) + loss-minimising flux, controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml:ros2_ws/config/controllers_blended_estimator.yaml:ros2_ws/config/controllers_loss_min_flux.yaml'}}
  - {strategy: {torque_controller: dtnc, speed_controller: ann}, estimator: {label: blended + drops (knee) + loss-minimising flux, controllers_file: 'ros2_ws/config/controllers.yaml:ros2_ws/config/controllers_vehicle.yaml:ros2_ws/config/controllers_drop_compensation.yaml:ros2_ws/config/controllers_blended_estimator.yaml:ros2_ws/config/controllers_loss_min_flux.yaml'}}
record: none
columns:
  - motors.fl.estimator_flux_error_rms_wb
  - motors.rr.estimator_flux_error_rms_wb
  - vehicle_speed_excursions_count
  - vehicle_speed_error_max_km_per_h
  - energy_net_j
  - energy_drawn_j
  - energy.copper_loss_j
  - energy.iron_loss_j
  - energy.inverter_switching_loss_j
  - commutations_per_s_mean

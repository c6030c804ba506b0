# Overlay of controllers.yaml (a further --params-file): the flux estimator knows the
# inverter's dead time and adds each commutation's blanking volt-seconds (t_d V_dc against the
# leg's current) to its flux estimates when it chooses the vector, the usual dead-time
# compensation of a drive's voltage model (ev_controllers.dtc.dead_time_feedforward). For a
# plant with ros2_ws/config/dead_time.plant.yaml (2 us).
/**/inverter_controller:
  ros__parameters:
    dtc:
      estimator_dead_time_s: 2.0e-06

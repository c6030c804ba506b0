# Overlay of controllers.yaml (a further --params-file): the blended flux estimator of the DTC
# family (ev_controllers/dtc.py, step 1): the voltage model corrected toward a current model of
# the machine (the dtc section's circuit and the measured speed) by a PI of crossover 15 rad/s
# (2.4 Hz): the voltage model above it (the stator frequency at 10 km/h is ~17 rad/s), the
# current model near standstill, where the pure integrator drifts on every error of R_s and of
# the drops. Layer it over controllers_drop_compensation.yaml to have both (docs/controllers.md).
/**/inverter_controller:
  ros__parameters:
    dtc:
      estimator_crossover_rad_per_s: 15.0

# Overlay of controllers.yaml (a further --params-file): the flux estimator takes the inverter's
# on-state drops off the applied volt-seconds, as a drive's voltage model does. For a plant
# with ros2_ws/config/inverter_losses.plant.yaml: the mean of its IGBT and diode
# characteristics (0.85 V + 6.0 mOhm, 0.80 V + 4.0 mOhm), the controller not knowing which
# device conducts. Without it the pure-integrator estimator drifts by ~0.03 Wb rms on the paper
# route (the drops are a few volts against the low back-EMF of a start). The threshold ramps
# through zero below 5 A: about half the current ripple of one active vector over a 50 us
# period ((2/3) 625 V 50 us / sigma L_s = 10.6 A peak to peak), within which a leg's mean
# current crosses zero while both of its devices conduct in turn. On WLTC class 3b the pure
# integrator still drifts at standstill with it (docs/controllers.md): use it with
# controllers_blended_estimator.yaml.
/**/inverter_controller:
  ros__parameters:
    dtc:
      estimator_device_threshold_v: 0.825
      estimator_device_slope_ohm: 0.005
      estimator_device_knee_a: 5.0

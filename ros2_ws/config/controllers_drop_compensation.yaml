# Overlay of controllers.yaml (a further --params-file): the flux estimator takes the inverter's
# on-state drops off the applied volt-seconds, as a drive's voltage model does. For a plant
# with ros2_ws/config/inverter_losses.plant.yaml (the FF200R12KE3 module at 125 C): the mean of
# its IGBT's and diode's output characteristics, each fitted as a threshold and a slope over
# 20-200 A (0.754 V + 6.4 mOhm and 0.755 V + 4.8 mOhm; the fits are within 14 % and 10 % of
# the curves there, a controller's model, not the plant's), the controller not knowing which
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
      estimator_device_threshold_v: 0.755
      estimator_device_slope_ohm: 0.0056
      estimator_device_knee_a: 5.0

# Overlay of controllers.yaml: DTFC with the symmetric torque-error combination (the one
# conventional DTC uses) instead of the paper's Table 1 as printed, which treats the two
# conflicts (eTem1 = P, eTem2 = N) -> N and (N, P) -> Z differently. With four equal motors the
# two never differ (no conflict arises); with two different motors on one inverter they do:
#   python -m ev_rig.compare --scenario hot_rl_motor --torque-controller dtfc \
#       --controller-params ros2_ws/config/controllers.yaml:ros2_ws/config/dtfc_symmetric.yaml
/**/inverter_controller:
  ros__parameters:
    dtfc:
      surface_file: dtfc_surface_symmetric.npz

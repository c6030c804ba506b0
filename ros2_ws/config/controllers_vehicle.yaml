# Overlay of controllers.yaml for vehicle mechanics (the rig layers it on top in vehicle mode,
# as a second --params-file): only the keys that differ. Drive sizing for WLTC class 3b is in
# docs/wltp.md.
/**/inverter_controller:
  ros__parameters:
    # In vehicle mode each wheel carries a quarter of the car through its tyre: the speed loop
    # sees J_v = J_eq + M R^2 / 4 = 0.902 + 1540 * 0.32^2 / 4 = 40.3 kg m2 (45 x the shaft
    # alone). Double pole at w_n = 4 rad/s on it: kp = 2 w_n J_v = 322, ki = w_n^2 J_v = 645.
    # (The paper's 25 rad/s would need kp = 2000: through the stiff tyre at low speed that
    # loop is not stable at Tc = 1 ms.)
    speed_pi:
      kp_n_m_s_per_rad: 322.0
      ki_n_m_per_rad: 645.0
      # WLTC 3b's hardest point (1.67 m/s2 from rest) needs 218 N m per wheel with direct
      # drive; 250 N m (2.55 x rated, ~60 A rms per motor for seconds) leaves the loop a
      # margin to catch up. Sizing in docs/wltp.md.
      torque_limit_n_m: 250.0
    # The fuzzy and neural PIs keep their PI equivalent (controllers.yaml): DE = 0.01 rad/s
    # per tick (full torque accelerates a wheel by 250 / 40.3 / 1000 = 0.006 rad/s per tick),
    # K_u = kp DE / a = 322 * 0.01 / 1.41 = 2.28 N m, E = K_u a / (ki Tc) = 5.0 rad/s.
    speed_fl:
      error_scale_rad_per_s: 5.0
      error_change_scale_rad_per_s: 0.01
      output_scale_n_m: 2.28
      torque_limit_n_m: 250.0
    speed_ann:
      error_scale_rad_per_s: 5.0
      error_change_scale_rad_per_s: 0.01
      output_scale_n_m: 2.28
      torque_limit_n_m: 250.0
    # Regenerate up to the motor's limit, then the friction brakes (series blending); the
    # plant's brakes saturate at brake_torque_max_n_m (plant.yaml).
    friction_brake:
      torque_limit_n_m: 1500.0
      gear_ratio: 1.0

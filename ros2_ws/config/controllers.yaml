# Controller parameters (ROS 2 params-file layout: the nodes and the composed runner read it).
# Every key is required; an unknown key is an error. SI units, named in the keys.
differential:
  ros__parameters:
    # The controller's knowledge of the car (paper Fig 3: L_w, d_w, R_w); equal to plant.yaml.
    wheelbase_m: 2.5
    track_width_m: 1.5
    wheel_radius_m: 0.32

/**/inverter_controller:
  ros__parameters:
    torque_controller: dtc
    speed_controller: pi
    # PI on the wheel speed, giving the motor torque reference. Tuned on J_eq = 0.902 kg m2
    # (rotor 0.102 + wheel 0.8, gear 1) as a double pole at w_n = 25 rad/s:
    # kp = 2 w_n J_eq = 45, ki = w_n^2 J_eq = 564 (docs/controllers.md).
    speed_pi:
      kp_n_m_s_per_rad: 45.0
      ki_n_m_per_rad: 564.0
      # ~1.5 x the 98 N m rated torque: the short-time rating of the drive.
      torque_limit_n_m: 150.0
    dtc:
      # Rated stator flux: 326.6 V peak / 314.2 rad/s = 1.04 Wb less the R_s drop.
      flux_reference_wb: 0.95
      flux_band_wb: 0.01
      # The paper's hysteresis band, +/-0.5 N m.
      torque_band_n_m: 0.5
      r_s_ohm: 0.2147
      pole_pairs: 2
      # Pure integrator: the measured volt-seconds are exact and the sensors have no offset; a
      # 2 rad/s leak made the estimate 10 % wrong at the low frequencies of the start
      # (docs/controllers.md).
      estimator_leak_rad_per_s: 0.0
      master_guard_n_m: 1.0
      master_dwell_s: 0.001

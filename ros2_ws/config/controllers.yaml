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
    # Fuzzy PI (Mamdani, 5 x 5 MacVicar-Whelan rules, ev_controllers/fuzzy.py), velocity form.
    # The surface's slope at the origin is a = 1.41 per input, so near zero it is the PI
    # above: K_u = kp DE / a = 6.38 N m, E = K_u a / (ki Tc) = 16 rad/s. DE = 0.2 rad/s per
    # tick lets the error change at the full-torque acceleration (150 N m / 0.9 kg m2 = 0.17
    # rad/s per tick) without saturating that input (docs/controllers.md).
    speed_fl:
      error_scale_rad_per_s: 16.0
      error_change_scale_rad_per_s: 0.2
      output_scale_n_m: 6.38
      torque_limit_n_m: 150.0
      surface_file: fl_speed_surface.npz
    # Neural speed controller: a 2-8-1 net trained by Levenberg-Marquardt on the fuzzy PI's
    # map (python -m ev_rig.train speed_ann), with the same scales.
    speed_ann:
      error_scale_rad_per_s: 16.0
      error_change_scale_rad_per_s: 0.2
      output_scale_n_m: 6.38
      torque_limit_n_m: 150.0
      weights_file: ann_speed_weights.npz
    # The estimator, flux reference, bands and VMSC of all three torque controllers.
    dtc:
      # Rated stator flux: 326.6 V peak / 314.2 rad/s = 1.04 Wb less the R_s drop.
      flux_reference_wb: 0.95
      flux_band_wb: 0.01
      # The paper's hysteresis band, +/-0.5 N m.
      torque_band_n_m: 0.5
      # The controller's model of the machine: the nameplate machine's T circuit (plant.yaml's
      # values). The voltage model uses r_s_ohm; the blended estimator's current model and the
      # loss-minimising flux the rest.
      r_s_ohm: 0.2147
      r_r_ohm: 0.2205
      l_s_h: 0.065181
      l_r_h: 0.065181
      l_m_h: 0.06419
      pole_pairs: 2
      # Pure integrator: the measured volt-seconds are exact and the sensors have no offset; a
      # 2 rad/s leak made the estimate 10 % wrong at the low frequencies of the start
      # (docs/controllers.md).
      estimator_leak_rad_per_s: 0.0
      # The voltage model alone (the paper's estimator); controllers_blended_estimator.yaml
      # blends in the current model below a crossover (docs/controllers.md).
      estimator_crossover_rad_per_s: 0.0
      master_guard_n_m: 1.0
      master_dwell_s: 0.001
      # Which motor's flux the vector regulates: vmsc (the paper's: the motor with the lower
      # |torque|, with the guard and dwell above), fixed_front, fixed_rear, or mean (the
      # mean of both motors' flux and torque estimates: averaged parallel control).
      master_strategy: vmsc
      # The estimator's model of the inverter's device drops, V0 + r |i| per pole: none (the
      # paper's ideal inverter); controllers_drop_compensation.yaml matches the inverter-loss
      # overlay of the plant (inverter_losses.plant.yaml).
      estimator_device_threshold_v: 0.0
      estimator_device_slope_ohm: 0.0
      # 0: the drop jumps with the current's sign (the threshold model as a datasheet gives it)
      estimator_device_knee_a: 0.0
      # 0: the estimator does not know the inverter's dead time (ideal switching, the paper's)
      estimator_dead_time_s: 0.0
      # 0: each law acts on the samples of the period it switches in (the paper's ideal);
      # controllers_sample_delay.yaml: 1, a DSP's one-period computation delay
      sample_delay_periods: 0
      # 0: nothing limits a motor's current (the paper's ideal drive);
      # controllers_current_limit.yaml: the limit from the motor's and the module's ratings,
      # derated with the winding temperature
      current_limit_a: 0.0
      winding_derating_start_degc: 130.0
      winding_derating_span_k: 0.0
      # and by the inverter's hottest junction (a plant whose junctions follow the losses,
      # junction_temperature.plant.yaml): span 0, none
      junction_derating_start_degc: 110.0
      junction_derating_span_k: 0.0
    # Fuzzy DTC: Table 1 as printed (rules: paper); dtfc_surface_symmetric.npz is the
    # symmetric form that conventional DTC uses (python -m ev_controllers.fuzzy rebuilds both).
    dtfc:
      surface_file: dtfc_surface_paper.npz
    # Neural DTC: 4-10-10-3, trained on conventional-DTC bags (python -m ev_rig.train dtnc).
    dtnc:
      weights_file: dtnc_weights.npz
    # The flux reference (ev_controllers/flux.py): rated (dtc.flux_reference_wb at every load,
    # the paper's) or loss_minimising (the copper + iron optimum of the torque asked, with
    # the limits below; controllers_loss_min_flux.yaml switches it on).
    flux:
      strategy: rated
      # The controller's iron-loss model for the optimum (that of
      # ros2_ws/config/iron_loss.plant.yaml); the circuit is the dtc section's.
      iron_hysteresis_w_per_hz_wb2: 3.6
      iron_eddy_w_per_hz2_wb2: 0.048
      # Breakdown torque at imposed stator flux 739 psi^2 N m: 150 N m at 0.45 Wb.
      minimum_flux_wb: 0.45
      # 0.5 Wb (floor to rated) in 50 ms: ~5 rotor-flux time constants (sigma L_r / R_r).
      rate_limit_wb_per_s: 10.0
      # Parked: wheel reference and speed below 0.05 rad/s (0.06 km/h) for 1 s, |T*| < 2 N m;
      # a reference that leaves it ends the parking at once.
      standstill_speed_rad_per_s: 0.05
      standstill_torque_n_m: 2.0
      standstill_hold_s: 1.0
      # ~3 x sigma L_r / R_r = 27 ms of magnetising before torque after a standstill.
      premagnetisation_s: 0.03
      # Twice the torque band: the law applies active vectors (which build the flux).
      premagnetisation_torque_n_m: 1.0
    # The paper's drive has no friction brakes: the motors do all the braking (0 disables).
    # controllers_vehicle.yaml gives the WLTP car its brakes.
    friction_brake:
      torque_limit_n_m: 0.0
      gear_ratio: 1.0

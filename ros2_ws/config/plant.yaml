# Plant parameters (ROS 2 params-file layout: the plant node and the composed runner read it).
# Every key is required; an unknown key is an error. SI units, named in the keys.
plant:
  ros__parameters:
    # 15 kW, 400 V, 50 Hz, 1460 rpm, 4-pole squirrel-cage machine: the preset used across this
    # line of EV papers (values as the rig's design records them, docs/plant.md; a documented
    # choice, not a citation). l_s_h = L_ls + L_m = 0.000991 + 0.06419; likewise l_r_h.
    motor:
      r_s_ohm: 0.2147
      r_r_ohm: 0.2205
      l_s_h: 0.065181
      l_r_h: 0.065181
      l_m_h: 0.06419
      pole_pairs: 2
      j_kg_m2: 0.102
      friction_n_m_s_per_rad: 0.009541
      rated_torque_n_m: 98.0
      # Iron loss P_fe = (k_h f + k_e f^2) psi_s^2: none, as in the paper's model;
      # ros2_ws/config/iron_loss.plant.yaml is an overlay with a 15 kW motor's.
      iron_hysteresis_w_per_hz_wb2: 0.0
      iron_eddy_w_per_hz2_wb2: 0.0
      # The main inductance is the linear l_m_h (the paper's machine) unless the keys
      # magnetising_current_a and magnetising_flux_wb give a magnetising curve (|i_m| A,
      # |psi_m| Wb breakpoints; ROS parameters cannot be empty lists, so the linear machine
      # leaves them out): saturation.plant.yaml is an overlay with one.
    # Default surface: dry asphalt (B, C, D, E). Per-wheel surfaces come with the road.
    tyre:
      b: 10.0
      c: 1.9
      d: 1.0
      e: 0.97
    vehicle:
      mass_kg: 1540.0
      # I_z ~ m (L/2)^2 * 1.0 for a compact car; wheel = rim + tyre without the rotor.
      yaw_inertia_kg_m2: 2400.0
      wheel_radius_m: 0.32
      wheel_inertia_kg_m2: 0.8
      # In-wheel direct drive as in the paper (sizing for WLTC 3b may change it).
      gear_ratio: 1.0
      frontal_area_m2: 2.6
      drag_coefficient: 0.30
      rolling_resistance_coefficient: 0.01
      air_density_kg_per_m3: 1.2
      wheelbase_m: 2.5
      track_width_m: 1.5
      cg_to_front_axle_m: 1.2
      cg_height_m: 0.5
      # Per tyre; axle stiffness is twice this. Rear stiffer: a mildly understeering car.
      cornering_stiffness_front_n_per_rad: 45000.0
      cornering_stiffness_rear_n_per_rad: 50000.0
      load_transfer_time_constant_s: 0.02
      # F_rr = C_rr M g cos(a) tanh(v / scale): full rolling resistance above ~3 x scale.
      rolling_resistance_speed_scale_m_per_s: 0.05
      # Slip denominators never fall below this speed: finite slip at rest and a bounded tyre
      # stiffness (R^2 N B C D / (J v_floor) ~ 8e3 /s), so RK4 at h = 50 us stays well inside
      # its stability limit (h lambda ~ 0.4 < 2.8; docs/plant.md).
      slip_speed_floor_m_per_s: 1.0
      # Disc brakes of a 1.5 t car: ~1.0 g on dry asphalt needs ~1200 N m per wheel.
      brake_torque_max_n_m: 1500.0
      # Full brake torque above ~3 x 0.5 rad/s (0.5 km/h); the smooth sign's slope T/scale =
      # 3000 N m s/rad on J_eq 0.9 kg m2 gives h lambda = 0.17 at h = 50 us: well inside RK4's
      # stability limit.
      brake_speed_scale_rad_per_s: 0.5
    # 168 cells in series (NMC-like OCV curve, 3.0 .. 4.18 V per cell), 60 Ah: 37 kWh, ~625 V.
    battery:
      capacity_ah: 60.0
      r_internal_ohm: 0.25
      soc_breakpoints: [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
      ocv_v: [504.0, 580.0, 596.0, 608.0, 617.0, 625.0, 637.0, 650.0, 665.0, 682.0, 702.0]
      soc_initial: 0.9
      # Film DC-link of two ~30 kW inverters (~0.5 mF each). R_b C = 0.25 ms = 5 Ts: the
      # battery sees the period-mean current, the capacitor the 20 kHz ripple; 1 / (R_b C)
      # = 4000 /s gives h lambda = 0.2 at h = 50 us, well inside RK4's stability limit.
      dc_link_capacitance_f: 0.001
    # Conduction and switching losses per device of both inverters and their dead time
    # (ev_plant.params.InverterLossParams). All zero: ideal switches, the paper's assumption
    # and the rig's default; ros2_ws/config/inverter_losses.plant.yaml is an overlay with a
    # 1200 V module's.
    inverter:
      igbt_threshold_v: 0.0
      igbt_slope_ohm: 0.0
      diode_threshold_v: 0.0
      diode_slope_ohm: 0.0
      turn_on_energy_j: 0.0
      turn_off_energy_j: 0.0
      recovery_energy_j: 0.0
      reference_current_a: 200.0
      reference_voltage_v: 600.0
      dead_time_s: 0.0
      # The module's nominal collector current I_C,nom: a 1200 V, 200 A half-bridge module per
      # leg (Infineon FF200R12KE3's class) fits two 15 kW motors per inverter.
      rated_current_a: 200.0
      # A datasheet part of the device data instead of the hand values above (ev_plant.devices;
      # inverter_losses.plant.yaml names one), its drops at this junction temperature (C).
      part: ''
      junction_temperature_degc: 125.0
    # The inverters' junction temperatures (ev_plant.params.InverterThermalParams,
    # ev_plant.power_thermal): each device on its datasheet part's Foster network, the
    # modules on one heatsink per inverter, the heatsink to the coolant. coupled false: every
    # junction at inverter.junction_temperature_degc (junction_temperature.plant.yaml couples
    # them). Estimates, not a datasheet's (none was at hand for a cold plate):
    # - coolant 65 C: an automotive water-glycol loop's inlet for power electronics;
    # - heatsink to coolant 0.02 K/W per inverter: three 62 mm modules on a liquid cold plate
    #   at ~0.06 K/W each;
    # - heatsink capacitance 2000 J/K: ~2 kg of aluminium plate and baseplates (900 J/kg K);
    # - limit 125 C: the IGBT3 generation's operating junction temperature (FF200R12KE3), at
    #   which its switching data are given.
    inverter_thermal:
      coupled: false
      coolant_temperature_degc: 65.0
      heatsink_to_coolant_k_per_w: 0.02
      heatsink_capacitance_j_per_k: 2000.0
      junction_limit_degc: 125.0
    # The inverters' protection (ev_plant.params.ProtectionParams, ev_plant.protection): every
    # threshold 0, off, the paper's plant; protection.plant.yaml sets a drive's. A trip opens
    # all six switches of the inverter; on_trip: continue (gates off for the rest of the run)
    # or stop (the composed runner ends the run there).
    protection:
      overcurrent_a: 0.0
      dc_overvoltage_v: 0.0
      junction_limit_degc: 0.0
      on_trip: continue
      # Substeps per substep while an inverter's gates are off: its diodes' conduction band
      # is v_dc h / (sigma L_s) (ev_plant.inverter.open_inverter), ~1.7 A at 680 V and 5 us.
      substeps_when_tripped: 10
    # Each motor's thermal network (ev_plant.params.MotorThermalParams, ev_plant.motor_thermal):
    # winding, rotor cage and frame with stator core, to the ambient. Estimates for a 15 kW,
    # 4-pole TEFC machine of ~110 kg (IEC frame 160), not a datasheet's (none was at hand):
    # - capacitances from the masses: ~8 kg of copper (385 J/kg K) in the winding; ~4 kg of
    #   aluminium cage (900 J/kg K) and ~18 kg of rotor iron (460 J/kg K); ~65 kg of stator core
    #   and frame (460 J/kg K);
    # - frame to ambient: the rated losses of an IE3 15 kW machine (~1.2 kW at 92 %) raise the
    #   frame ~50 K, so 0.04 K/W; winding to frame: its ~600 W of copper loss ~30 K above the
    #   frame, 0.05 K/W; rotor to frame, across the air gap: ~300 W ~40 K above it, 0.13 K/W.
    #   At the rated point the winding settles ~80 K above the ambient, a class-B rise, and
    #   the time constants are ~2.5 min (winding) and ~20 min (frame);
    # - coefficients: annealed copper 0.00393 /K, aluminium 0.00403 /K at 20 C (IEC 60028 and
    #   the aluminium conductor standards); the motor preset's resistances taken at 25 C;
    # - limit: insulation class F, 155 C.
    # resistance_feedback false: the temperatures are computed and recorded, the resistances
    # stay the preset's (the paper's machine); motor_thermal.plant.yaml couples them back.
    motor_thermal:
      winding_capacitance_j_per_k: 3000.0
      rotor_capacitance_j_per_k: 12000.0
      frame_capacitance_j_per_k: 30000.0
      winding_to_frame_k_per_w: 0.05
      rotor_to_frame_k_per_w: 0.13
      frame_to_ambient_k_per_w: 0.04
      ambient_temperature_degc: 25.0
      reference_temperature_degc: 25.0
      stator_temperature_coefficient_per_k: 0.00393
      rotor_temperature_coefficient_per_k: 0.00403
      winding_limit_degc: 155.0
      resistance_feedback: false
    sim:
      # Vehicle-control period: the driver and the electronic differential run at this rate
      # (as a vehicle controller does), the inverter controllers hold its reference between.
      tv_s: 0.01
      tc_s: 0.001
      ts_s: 5.0e-05
      # One RK4 step per switching period: the convergence study (docs/plant.md) shows
      # 4th-order convergence and a torque error of ~2e-3 N m (0.4 % of the DTC band) at h = ts.
      h_s: 5.0e-05
      mechanics: motor_only

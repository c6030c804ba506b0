# Overlay of plant.yaml (a further --params-file): every motor's main inductance saturates
# along a magnetising curve (ev_plant.params.MotorParams.magnetising_*, ev_plant.motor).
# A justified estimate, not a measured curve (none was at hand for the 15 kW machine): linear
# with the preset's L_m = 0.06419 H up to 0.963 Wb at 15 A, just above the rated main flux
# (0.936 Wb at 14.6 A at no load: the rated stator flux 0.95 Wb less the leakage's share), then
# the knee of a typical 4-pole cage machine's no-load curve: +14 % flux for +33 % current,
# +30 % for 2 x, +43 % for 3.3 x, and beyond 100 A the last slope (2.4 mH). At the rated point the
# machine is the linear preset's, so the paper's results and their checks hold; above it
# (the ice-patch slave's 1.43 Wb, a max-flux study) flux costs current.
plant:
  ros__parameters:
    motor:
      magnetising_current_a: [0.0, 15.0, 20.0, 30.0, 50.0, 100.0]
      magnetising_flux_wb: [0.0, 0.96285, 1.10, 1.25, 1.38, 1.50]

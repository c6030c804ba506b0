# Overlay of plant.yaml (a further --params-file): the inverters' protection as a drive has it
# (ev_plant.params.ProtectionParams). A trip opens all six switches of the inverter and the run
# goes on with its gates off; the trip is recorded (/plant/state trip_* channels) and named by
# the analysis.
# - overcurrent 400 A per leg: a desaturation detector at the module's repetitive peak
#   current, 2 x I_C,nom of the 200 A module (FF200R12KE3: I_CRM = 400 A);
# - DC link 850 V: 1.2 x the full battery's 702 V, leaving the 1200 V module ~350 V for the
#   turn-off overshoot;
# - no junction over-temperature: it needs the junctions coupled (junction_protection.plant.yaml
#   adds it on top of junction_temperature.plant.yaml).
#
#   python -m ev_rig.run --plant-overlay protection.plant.yaml --analyze
plant:
  ros__parameters:
    protection:
      overcurrent_a: 400.0
      dc_overvoltage_v: 850.0

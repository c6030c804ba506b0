# Overlay of plant.yaml, inverter_losses.plant.yaml, junction_temperature.plant.yaml and
# protection.plant.yaml (further --params-file's): the junction over-temperature protection,
# at 150 C, 25 K below the device data's maximum junction temperature (175 C for the
# FF200R12KE3's IGBT and diode), checked per control tick on every device of the inverter.
#
#   python -m ev_rig.run --plant-overlay inverter_losses.plant.yaml:junction_temperature.plant.yaml:protection.plant.yaml:junction_protection.plant.yaml --analyze
plant:
  ros__parameters:
    protection:
      junction_limit_degc: 150.0

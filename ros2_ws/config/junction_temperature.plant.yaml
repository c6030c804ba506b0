# Overlay of plant.yaml and inverter_losses.plant.yaml (a further --params-file): the inverters'
# junction temperatures follow their losses (ev_plant.power_thermal): each IGBT and diode on the
# part's Foster network, the modules on the inverter's heatsink, the heatsink to a 65 C coolant
# (plant.yaml's inverter_thermal gives the estimates), and every drop at its device's present
# junction temperature, interpolated between the data's 25 and 125 C curves (beyond 125 C
# extrapolated linearly: the switching energies stay the data's 125 C ones).
#
#   python -m ev_rig.run --plant-params ros2_ws/config/plant.yaml:ros2_ws/config/inverter_losses.plant.yaml:ros2_ws/config/junction_temperature.plant.yaml --analyze
plant:
  ros__parameters:
    inverter_thermal:
      coupled: true

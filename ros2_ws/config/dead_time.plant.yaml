# Overlay of plant.yaml (and of inverter_losses.plant.yaml, which it combines with): both
# inverters' dead time, the interlock delay after each commutation of a leg during which both
# of its gates are off and the pole voltage follows the current's direction (ev_plant.params.
# InverterLossParams, ev_plant.inverter.blanked_inverter).
#
# 2 us: a common interlock delay for 1200 V, 200 A IGBT modules, the class of the rig's
# inverters (inverter_losses.plant.yaml's FF200R12KE3): their turn-off delay and fall time at
# 125 C are ~0.5-0.7 us together, and the gate driver's spread takes the rest of the margin.
# Typical of the class (the device data has no switching times). At Ts = 50 us a commutation's blanking is 4 % of
# its period.
#
#   python -m ev_rig.run --plant-params \
#     ros2_ws/config/plant.yaml:ros2_ws/config/inverter_losses.plant.yaml:ros2_ws/config/dead_time.plant.yaml
plant:
  ros__parameters:
    inverter:
      dead_time_s: 2.0e-06

# Overlay of controllers.yaml (a further --params-file): each motor's stator current limited,
# and the limit derated with the winding temperature (ev_controllers.dtc, step 6), in every
# law of the DTC family, for both motors of an inverter, master and slave alike.
# - current_limit_a 100 A (amplitude, the peak of a phase current): the two motors of a side
#   share each leg of one 200 A module (plant.yaml inverter.rated_current_a, I_C,nom of the
#   FF200R12KE3 class), so each gets at most half of it; for the 15 kW motor that is ~2.5
#   times its rated current (98 N m at 0.95 Wb takes ~39 A amplitude in the machine model,
#   ev_controllers.dtc.current_limited_torque) and leaves the paper's 150 N m torque limit
#   (~56 A) untouched in steady state. The limit rises to 2 x I_lim = 200 A per leg.
# - derating from 130 C of winding temperature to no torque at 155 C, insulation class F's
#   limit (plant.yaml motor_thermal.winding_limit_degc): a 25 K margin, as drives derate
#   ahead of the class limit rather than at it.
# - no derating by the inverter's junctions here: it needs a plant whose junctions follow the
#   losses (junction_temperature.plant.yaml); then, e.g., junction_derating_start_degc 110
#   and junction_derating_span_k 15 derate to none at the IGBT3's 125 C.
/**/inverter_controller:
  ros__parameters:
    dtc:
      current_limit_a: 100.0
      winding_derating_start_degc: 130.0
      winding_derating_span_k: 25.0

# Overlay of plant.yaml (a second --params-file): both inverters' conduction and switching
# losses from a datasheet part of the device data (ev_plant.devices: transistordatabase's
# digitized datasheets, read from its JSON files): Infineon FF200R12KE3, a 1200 V, 200 A
# half-bridge IGBT3 module (62 mm), one per leg, the class that fits this drive (a ~625 V bus,
# two 15 kW motors per inverter, up to ~130 A rms per leg at the 250 N m limit).
# - conduction: the IGBT's and the diode's output characteristics (25 and 125 C, V_GE 15 V),
#   interpolated in current and in junction temperature, here at T_j = 125 C;
# - switching: E_on, E_off (IGBT) and E_rr (diode) against current at 600 V, 125 C, R_G
#   3.6 ohm, scaled with V_dc / 600 V;
# - above the curves' last points (~390 A) the drops and energies go on with the last slope,
#   below the energy curves' first points (~27-29 A) linearly to 0 J at 0 A (a bag records
#   these notes in rig.devices).
# The junction temperature is fixed: 125 C, the datasheet's switching condition and a
# typical working T_j of such a module (its T_vj,op max is 125 C for switching, 150 C abs.).
plant:
  ros__parameters:
    inverter:
      part: Infineon_FF200R12KE3
      junction_temperature_degc: 125.0

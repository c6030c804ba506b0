# Overlay of plant.yaml (a second --params-file): both inverters with the losses of a 1200 V,
# 200 A IGBT4 six-pack module, the class that fits this drive (625 V bus, two 15 kW motors,
# ~63 A rms per motor at the 250 N m limit, so up to ~130 A rms per leg), taking Infineon's
# FS200R12KT4R (EconoPACK 3, trench/fieldstop IGBT4 with emitter-controlled diodes) as the
# part. Values at T_vj = 125 C, V_GE = +/-15 V.
#
# PROVENANCE - READ BEFORE USING THE LOSS FIGURES:
# - V_CE,sat = 2.05 V at I_C = 200 A, 125 C ("Collector-emitter saturation voltage", the IGBT
#   characteristic-values table of the datasheet; 1.75 V at 25 C, 2.10 V at 150 C): checked
#   against the datasheet's text.
# - The split of V_CE,sat into V_CE0 + r_CE I (the output characteristic, figure "I_C =
#   f(V_CE)"), the diode's V_F0 + r_F I, and E_on, E_off, E_rec at 200 A / 600 V (the switching
#   tables) could NOT be checked here (the figures and those tables were not readable): the
#   values below are typical of this module class (an IGBT4 200 A part's E_on ~ 15-20 mJ,
#   E_off ~ 20-25 mJ, E_rec ~ 10-15 mJ at 125 C) and must be replaced by the datasheet's
#   before the loss results are quoted. The model (ev_plant.inverter) does not depend on them.
plant:
  ros__parameters:
    inverter:
      # 0.85 V + 200 A x 6.0 mOhm = 2.05 V: the table's V_CE,sat at 125 C (checked).
      igbt_threshold_v: 0.85
      igbt_slope_ohm: 0.006
      # 0.80 V + 200 A x 4.0 mOhm = 1.60 V (typical of the class; not checked).
      diode_threshold_v: 0.80
      diode_slope_ohm: 0.004
      # at I_ref = 200 A, V_ref = 600 V, 125 C (typical of the class; not checked)
      turn_on_energy_j: 0.017
      turn_off_energy_j: 0.022
      recovery_energy_j: 0.012
      reference_current_a: 200.0
      reference_voltage_v: 600.0

# Scenario d of the VMSC study (long: python -m ev_rig.vmsc --long): the rear-right tyre is
# worn, its rolling radius 2 % below the others', on WLTC class 3b in vehicle mechanics. The
# right inverter's rear motor must turn 2 % faster than the front one for the same ground speed.
name: worn_tyre_rr
description: rear-right tyre radius -2 %, WLTC class 3b, vehicle
route: wltc_class3b
mechanics: vehicle
plant_overlays: [worn_tyre_rr.plant.yaml]

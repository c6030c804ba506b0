# Scenario b of the VMSC study: the front-left wheel crosses a patch of ice for 1 s on the
# 70 km/h straight of the paper route (route paper_route_ice_patch), vehicle mechanics. The
# left inverter's two motors then see very different loads: the front one almost none.
name: ice_patch_fl
description: front-left wheel on ice for 1 s at 70 km/h (2.5-3.5 s), paper route, vehicle
route: paper_route_ice_patch
mechanics: vehicle

# Scenario c of the VMSC study: a start from rest on a mu-split road, the left wheels on ice
# and the right ones on dry asphalt (route mu_split_start, 10 s), vehicle mechanics.
name: mu_split_start
description: start from rest, left wheels on ice, right wheels on dry asphalt, vehicle, 10 s
route: mu_split_start
mechanics: vehicle

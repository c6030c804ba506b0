# The paper's 20 s route (Mateke et al. 2023, Table 2 and Figs 7-9). Edit freely: every key of
# every phase is required; an unknown key is an error.
#
# A phase runs from the previous phase's t_end_s (0 for the first) to its own t_end_s. Its speed
# reference ramps linearly from the previous phase's speed to speed_km_per_h over speed_ramp_s
# from the phase start (0: a step), then holds. Steering angle (front road wheels, > 0 turns
# right), grade and surface step at the phase start.
#
# Ramps: the paper says the car "leaves the stop state to reach 70 km/h at t = 2 s" and covers
# 290 m in 20 s; a linear 0 -> 70 km/h ramp over the first 2 s and steps at the later phase
# changes give 290.3 m for an ideal follower (a step start would give 309.7 m), so that is the
# reading chosen here. The steps make the later phase changes the rise-time and overshoot tests
# of the paper's Table 3.
#
# surface: 'default' is the tyre of plant.yaml; dry, wet, snow, ice are the magic-formula sets of
# ev_plant.mechanics.SURFACES. One name sets all four wheels; a mapping naming every wheel sets
# each (a mu-split: surface: {fl: ice, rl: ice, fr: dry, rr: dry}). An optional top-level list
# `patches` puts given wheels on another surface over a time window, whatever the phase says:
#   patches:
#     - {wheels: [fl], surface: ice, t_start_s: 2.5, t_end_s: 3.5}
# (paper_route_ice_patch.yaml). A patch must lie within the route.
name: paper_route
description: Mateke et al. 2023, Table 2 - start, turns at 50 km/h, 10 % slope, 290 m in 20 s
phases:
  - {name: start, t_end_s: 2.0, speed_km_per_h: 70.0, speed_ramp_s: 2.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: straight, t_end_s: 4.0, speed_km_per_h: 70.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: right turn, t_end_s: 9.5, speed_km_per_h: 50.0, speed_ramp_s: 0.0,
     steering_angle_deg: 7.0, grade_percent: 0.0, surface: default}
  - {name: straight, t_end_s: 12.0, speed_km_per_h: 70.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}
  - {name: left turn, t_end_s: 17.5, speed_km_per_h: 50.0, speed_ramp_s: 0.0,
     steering_angle_deg: -7.0, grade_percent: 0.0, surface: default}
  - {name: slope, t_end_s: 19.0, speed_km_per_h: 40.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 10.0, surface: default}
  - {name: straight, t_end_s: 20.0, speed_km_per_h: 50.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0, surface: default}

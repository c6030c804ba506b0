# A start from rest on a mu-split road: the left wheels on ice, the right ones on dry asphalt
# (a per-wheel surface: a mapping that names every wheel). The speed reference ramps to
# 30 km/h in 5 s (0.6 m/s2: within what the dry side alone can give) and holds.
name: mu_split_start
description: start from rest to 30 km/h in 5 s, left wheels on ice, right wheels dry, 10 s
phases:
  - {name: start, t_end_s: 5.0, speed_km_per_h: 30.0, speed_ramp_s: 5.0,
     steering_angle_deg: 0.0, grade_percent: 0.0,
     surface: {fl: ice, rl: ice, fr: dry, rr: dry}}
  - {name: hold, t_end_s: 10.0, speed_km_per_h: 30.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 0.0,
     surface: {fl: ice, rl: ice, fr: dry, rr: dry}}

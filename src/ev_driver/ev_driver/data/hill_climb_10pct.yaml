# A duty cycle that heats a drive: from standstill up a 10 % grade for 60 s with a speed
# reference out of reach (150 km/h), so the speed loops hold their torque limit the whole
# minute. Every key of every phase is required (paper_route.yaml explains them).
name: hill_climb_10pct
description: 10 % grade from standstill at the torque limit for 60 s (reference 150 km/h)
phases:
  - {name: climb, t_end_s: 60.0, speed_km_per_h: 150.0, speed_ramp_s: 0.0,
     steering_angle_deg: 0.0, grade_percent: 10.0, surface: default}

# The paper's 20 s route (paper_route.yaml, whose comments explain the format) with a patch of
# ice under the front-left wheel for 1 s on the 70 km/h straight (2.5-3.5 s). A patch puts the
# wheels it names on its surface from t_start_s to t_end_s, whatever the phase says.
name: paper_route_ice_patch
description: paper route, front-left wheel on ice for 1 s at 70 km/h (2.5-3.5 s)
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
patches:
  - {wheels: [fl], surface: ice, t_start_s: 2.5, t_end_s: 3.5}

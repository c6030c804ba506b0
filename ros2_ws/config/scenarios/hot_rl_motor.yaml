# Scenario a of the VMSC study: the rear-left motor runs hot. Its rotor resistance is 30 %
# above the other three (a cage ~75 K warmer than the one the controller was tuned on), so on
# the left inverter two motors with different slip-torque curves share one voltage vector.
# Paper route, motor_only mechanics (the paper's assumption: each motor against its own share
# of the road load). python -m ev_rig.run --scenario hot_rl_motor
name: hot_rl_motor
description: rotor resistance +30 % on the rear-left motor, paper route, motor_only
route: paper_route
mechanics: motor_only
plant_overlays: [hot_rl_motor.plant.yaml]

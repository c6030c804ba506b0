# The master-strategy study as a sweep: python -m ev_rig.sweep ros2_ws/config/sweeps/vmsc.yaml,
# or python -m ev_rig.vmsc, which writes and runs this file (a test checks they agree). Each of
# the unequal-motor scenarios a, b, c (ros2_ws/config/scenarios) under each master strategy, the
# bags kept (the plots read them); the study's table.md, vmsc.json and a plot per scenario
# besides the sweep's table. About 1 min on 2 cores.
name: vmsc
base: {}
runs:
- scenario: hot_rl_motor
  master_strategy: vmsc
- scenario: hot_rl_motor
  master_strategy: fixed_front
- scenario: hot_rl_motor
  master_strategy: fixed_rear
- scenario: hot_rl_motor
  master_strategy: mean
- scenario: hot_rl_motor
  master_strategy: max_flux
- scenario: ice_patch_fl
  master_strategy: vmsc
- scenario: ice_patch_fl
  master_strategy: fixed_front
- scenario: ice_patch_fl
  master_strategy: fixed_rear
- scenario: ice_patch_fl
  master_strategy: mean
- scenario: ice_patch_fl
  master_strategy: max_flux
- scenario: mu_split_start
  master_strategy: vmsc
- scenario: mu_split_start
  master_strategy: fixed_front
- scenario: mu_split_start
  master_strategy: fixed_rear
- scenario: mu_split_start
  master_strategy: mean
- scenario: mu_split_start
  master_strategy: max_flux
record: scenario
report: vmsc

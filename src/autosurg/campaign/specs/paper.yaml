# The paper's scenarios with their default faults (a: the yellow ring slips during the move
# to the centre; a-transfer: the hand-over grasp misses), many seeds: episode i runs
# files[i % 5] with its own derived seed, at the dvrk profile.
name: paper
description: The paper's scenarios A, A with a transfer, B, C and the complete worst case, default faults, 10 seeds each, dvrk.
episodes: 50
seed: 0
scenarios:
  files: [a, a-transfer, b, c, complete]
profiles: [dvrk]
faults: {mix: default}
modes: [scenario]
optimize: scenario
sensor: camera
wall_budget_s: 900
time_budget_s: 400
targets: {success_rate: 0.95, unsafe_events: 0}

# 1000 random episodes at the dvrk profile with the default fault mix (issue 13's target:
# >= 95 % success and zero unsafe events).
name: robustness
description: 1000 random scenarios (1-4 rings, every pattern), default random fault mix, camera perception, dvrk.
episodes: 1000
seed: 0
scenarios:
  random: {}
profiles: [dvrk]
faults: {mix: random}
sensor: camera
wall_budget_s: 900
targets: {success_rate: 0.95, unsafe_events: 0}

# The CI run: a few short episodes (one ring each, on the base or held) at the dvrk profile,
# camera perception, calibration at start, one random disturbance each. Small on purpose:
# one dvrk episode takes about 30 s of wall time on a 2-core host.
name: smoke
description: A few short randomised dvrk episodes with one disturbance each (the CI run).
episodes: 4
seed: 0
scenarios:
  random: {min_rings: 1, max_rings: 1, weights: {base: 0.7, hand: 0.3}}
profiles: [dvrk]
faults: {mix: random, per_episode: [1, 1]}
sensor: camera
calibrate: auto
wall_budget_s: 600

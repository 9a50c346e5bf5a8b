name: complete
description: >
  Worst case of the paper's Table I: all four rings on the base, each on the half opposite
  its peg, so all four are handed over between the arms (28 actions in sequential mode).
arms: {psm1: left, psm2: right}
rings:
  red: {base: [0.045, 0.012]}
  blue: {base: [0.045, -0.02]}
  green: {base: [-0.045, 0.012]}
  yellow: {base: [-0.045, -0.02]}
planning: {mode: sequential, optimize: false}

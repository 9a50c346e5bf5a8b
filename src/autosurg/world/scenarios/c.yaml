name: c
description: >
  Paper scenario C. Every ring lies on the half of its own peg, so the two arms can work at
  the same time; in parallel mode the task takes half the steps.
arms: {psm1: left, psm2: right}
rings:
  red: {base: [-0.045, 0.012]}
  blue: {base: [-0.045, -0.02]}
  green: {base: [0.045, 0.012]}
  yellow: {base: [0.045, -0.02]}
planning: {mode: parallel, optimize: false}

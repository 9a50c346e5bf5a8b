name: a
description: >
  Paper scenario A. The red ring sits on a grey peg, so it must be extracted first; the
  yellow ring lies on PSM1's half while the yellow peg is on PSM2's half, so it must be
  handed over at the centre. Red is the closest ring to PSM1 (the optimisation picks it first).
arms: {psm1: left, psm2: right}
rings:
  red: {peg: grey1}
  yellow: {base: [-0.05, -0.055]}
planning: {mode: sequential, optimize: true}

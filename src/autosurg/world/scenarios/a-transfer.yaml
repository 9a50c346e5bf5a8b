name: a-transfer
description: >
  Variant of scenario A shown in the paper's video: blue and red rings. The red ring lies on
  PSM2's half and the red peg is on PSM1's, so it must be handed over; the blue ring is on
  PSM1's half beside its peg.
arms: {psm1: left, psm2: right}
rings:
  red: {base: [0.045, 0.0]}
  blue: {base: [-0.045, 0.0]}
planning: {mode: sequential, optimize: false}

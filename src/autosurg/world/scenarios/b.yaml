name: b
description: >
  Paper scenario B. The red ring sits on the blue peg and the blue ring on the red peg, so
  one of them must first go to a grey peg; the green ring is already on its peg and must
  not be touched.
arms: {psm1: left, psm2: right}
rings:
  red: {peg: blue}
  blue: {peg: red}
  green: {peg: green}
planning: {mode: sequential, optimize: false}

"""Physical constants of the peg-and-ring scene: board, pegs, rings, default layout, hand-over.

The one place these numbers live; the scenario loader, the simulator, perception, awareness,
motion and execution import them from here. Our own choice (DESIGN.md), not taken from a
source. World frame (board centre, z up, board top at z = 0), metres.
"""

from __future__ import annotations

#: Board extent along world x and y (m).
BOARD_SIZE: tuple[float, float] = (0.20, 0.14)
#: Peg cylinder radius and height above the board (m).
PEG_RADIUS = 0.002
PEG_HEIGHT = 0.025
#: Ring torus: radius of the core circle and of the tube (m).
RING_MAJOR_RADIUS = 0.007
RING_TUBE_RADIUS = 0.0015
#: Objects closer than this to the centre line x = 0 are reachable by both arms (m).
CENTRE_LINE_MARGIN = 0.005
#: Hand-over point above the board centre, reachable by both arms (m).
HANDOVER_POINT: tuple[float, float, float] = (0.0, 0.0, 0.04)

# Minimum clearances that keep a scene physically realisable (m): scenario validation, the
# scenario generator and the simulator's pusher all test against these.
#: Between two peg axes.
MIN_PEG_SPACING = 0.015
#: From a ring lying on the base (its centre) to a peg axis, so it does not rest on the peg.
MIN_RING_PEG_CLEARANCE = RING_MAJOR_RADIUS + RING_TUBE_RADIUS + PEG_RADIUS + 0.002
#: Between the centres of two rings lying on the base, so they do not overlap.
MIN_RING_SPACING = 2 * (RING_MAJOR_RADIUS + RING_TUBE_RADIUS) + 0.002

#: Default peg layout: peg name -> (x, y) on the board (m); a scenario may move, add or remove pegs.
DEFAULT_PEGS: dict[str, tuple[float, float]] = {
    "red": (-0.065, 0.035),
    "blue": (-0.065, -0.035),
    "green": (0.065, 0.035),
    "yellow": (0.065, -0.035),
    "grey1": (-0.03, 0.045),
    "grey2": (-0.03, -0.045),
    "grey3": (0.03, 0.045),
    "grey4": (0.03, -0.045),
}
#: Default tool-tip start positions of the arms (m).
DEFAULT_HOMES: dict[str, tuple[float, float, float]] = {
    "psm1": (-0.05, 0.0, 0.05),
    "psm2": (0.05, 0.0, 0.05),
}

__all__ = [
    "BOARD_SIZE",
    "CENTRE_LINE_MARGIN",
    "DEFAULT_HOMES",
    "DEFAULT_PEGS",
    "HANDOVER_POINT",
    "MIN_PEG_SPACING",
    "MIN_RING_PEG_CLEARANCE",
    "MIN_RING_SPACING",
    "PEG_HEIGHT",
    "PEG_RADIUS",
    "RING_MAJOR_RADIUS",
    "RING_TUBE_RADIUS",
]

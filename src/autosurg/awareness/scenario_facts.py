"""Sensed facts from a scenario's geometry (no robot, no camera): what ``autosurg plan`` and
the planning benchmarks plan from.

Reachability follows the paper (Fig. 1): the line x = 0 through the board centre splits the
board between the arms, each arm reaching what lies on the half it serves; objects within
``CENTRE_LINE_MARGIN`` of the line are reachable by both. A ring sitting on a peg is where
the peg is. Distances are from each arm's tool-tip start (``Scenario.homes``) to the ring's
centre on the board, rounded to integer millimetres, for the rings that arm reaches.

How this differs from :class:`autosurg.awareness.Situation` (what a run plans from): the
situation also asks each arm's inverse kinematics at the actual targets (grasp poses, the
extraction lift, placing holds) and leaves out pegs perception did not find, and its
distances are from the measured tool tips. With the simulator's layout every built-in
scenario gives both the same reachability (the PSMs reach the whole board; the tests check
it), so the difference shows only with another layout, a real robot or a missed peg.
"""

from __future__ import annotations

import math

from autosurg.world import ARMS, Scenario, SensedFacts
from autosurg.world.scene import CENTRE_LINE_MARGIN


def arms_serving(arm_sides: dict[str, str], x: float) -> list[str]:
    """Arms whose half of the board holds the point at ``x`` (world frame, metres); both arms
    within ``CENTRE_LINE_MARGIN`` of the centre line."""
    return [
        arm
        for arm in ARMS
        if abs(x) <= CENTRE_LINE_MARGIN or (arm_sides[arm] == "left" and x < 0) or (arm_sides[arm] == "right" and x > 0)
    ]


def arms_reaching(scenario: Scenario, xy: tuple[float, float]) -> list[str]:
    """Arms that reach the board point ``xy`` (world frame, metres)."""
    return arms_serving(scenario.arm_sides, xy[0])


def facts_from_scenario(scenario: Scenario) -> SensedFacts:
    """The facts a perfect sensor would report for the scenario's initial state."""
    reachable_rings: set[tuple[str, str]] = set()
    reachable_pegs: set[tuple[str, str]] = set()
    closed: set[str] = set()
    on: list[tuple[str, str]] = []
    in_hand: list[tuple[str, str]] = []
    distances: list[tuple[str, str, int]] = []
    for peg, xy in scenario.pegs.items():
        reachable_pegs.update((arm, peg) for arm in arms_reaching(scenario, xy))
    for colour, ring in scenario.rings.items():
        if ring.hand is not None:
            in_hand.append((ring.hand, colour))
            closed.add(ring.hand)
            continue
        ring_xy = scenario.ring_position(colour)
        if ring_xy is None:  # hidden: not part of the task until seen
            continue
        if ring.peg is not None:
            on.append((colour, ring.peg))
        for arm in arms_reaching(scenario, ring_xy):
            reachable_rings.add((arm, colour))
            hx, hy, hz = scenario.homes[arm]
            mm = round(1000.0 * math.sqrt((ring_xy[0] - hx) ** 2 + (ring_xy[1] - hy) ** 2 + hz**2))
            distances.append((arm, colour, mm))
    facts = SensedFacts(
        frozenset(reachable_rings),
        frozenset(reachable_pegs),
        tuple(on),
        tuple(in_hand),
        frozenset(closed),
        tuple(sorted(distances)),
    )
    return facts.validate()

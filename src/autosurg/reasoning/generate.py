"""Random sensed facts over every pattern :class:`~autosurg.world.SensedFacts` allows (seeded).

Per case: 1..``max_rings`` rings present, the others hidden (in no fact). Each ring lies on the
base, sits on its own peg, a grey peg or another colour's peg, or is held (free, or sitting on
any of those pegs, its own included). An arm's gripper may be closed on nothing. Each peg is
reached by psm1, psm2, both or neither, either by the side of the board it lies on (as
situation awareness senses a scene) or at random; each ring by the arms reaching its peg or,
in a third of the rings, by any set of arms, regardless of its peg (nothing in the format ties
them). So some rings reach nobody and some goals cannot be reached; in one case of thirty
nothing at all is reachable. Distances (integer mm, ties included) are sensed for most
reachable pairs. Every case passes ``validate()``.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from autosurg.world import ARMS, GREY_PEGS, PEG_NAMES, RING_COLOURS, SensedFacts

LEFT_PEGS = ("red", "blue", "grey1", "grey2")  # the default layout: psm1's half of the board
ARM_SETS = ((), ("psm1",), ("psm2",), ARMS)


@dataclass(frozen=True)
class Case:
    """One generated case.

    Attributes
    ----------
    facts : the sensed facts
    patterns : names of the patterns the case contains (what :func:`patterns_of` reports)
    """

    facts: SensedFacts
    patterns: frozenset


def random_facts(rng: random.Random, max_rings: int = 3) -> SensedFacts:
    """One consistent set of sensed facts (see the module docstring)."""
    n = rng.randint(1, max_rings)
    rings = rng.sample(RING_COLOURS, n)
    peg_arms: dict[str, tuple[str, ...]]
    if rng.random() < 0.5:  # as sensed from a scene: an arm reaches its half of the board
        peg_arms = {p: (("psm1",) if p in LEFT_PEGS else ("psm2",)) for p in PEG_NAMES}
        for p in rng.sample(PEG_NAMES, rng.randint(0, 2)):  # a peg near the centre line, or out of reach
            peg_arms[p] = rng.choice([(), ARMS])
    else:
        peg_arms = {p: rng.choice(ARM_SETS) for p in PEG_NAMES}
    # fewer grey pegs keep the independent search small; zero to four are reachable
    for p in rng.sample(GREY_PEGS, rng.randint(0, 4)):
        peg_arms[p] = ()
    nothing_reachable = rng.random() < 1 / 30
    if nothing_reachable:
        peg_arms = dict.fromkeys(PEG_NAMES, ())
    reach_pegs = {(a, p) for p, arms in peg_arms.items() for a in arms}
    free_pegs = list(PEG_NAMES)
    free_hands = list(ARMS)
    on: list[tuple[str, str]] = []
    in_hand: list[tuple[str, str]] = []
    reach_rings: set[tuple[str, str]] = set()
    for ring in rings:
        held = bool(free_hands) and rng.random() < 0.3
        where = rng.choice(["base", "base", "own", "grey", "colour"])  # held and "base": in a hand, on no peg
        peg: str | None = None
        if where == "own" and ring in free_pegs:
            peg = ring
        elif where == "grey":
            peg = rng.choice([p for p in free_pegs if p in GREY_PEGS] or [None])
        elif where == "colour":
            peg = rng.choice([p for p in free_pegs if p in RING_COLOURS and p != ring] or [None])
        if peg is not None:
            free_pegs.remove(peg)
            on.append((ring, peg))
        if held:
            arm = rng.choice(free_hands)
            free_hands.remove(arm)
            in_hand.append((arm, ring))
        arms: tuple[str, ...]
        if nothing_reachable:
            arms = ()
        elif peg is not None and rng.random() < 2 / 3:
            arms = peg_arms[peg]
        else:
            arms = rng.choice(ARM_SETS)
        reach_rings |= {(a, ring) for a in arms}
    closed = {a for a, _ in in_hand} | {a for a in free_hands if rng.random() < 0.2}
    distances = tuple(
        (a, r, rng.choice([20, 40, 40, 60, 90, 120])) for a, r in sorted(reach_rings) if rng.random() < 0.9
    )
    facts = SensedFacts(
        frozenset(reach_rings), frozenset(reach_pegs), tuple(on), tuple(in_hand), frozenset(closed), distances
    )
    return facts.validate()


def patterns_of(facts: SensedFacts) -> frozenset:
    """The patterns ``facts`` contain: where rings are, who reaches rings and pegs, closed
    empty grippers, hidden rings (pegs of every name are always sensed or not at random)."""
    found = set()
    present = facts.present_rings()
    found |= {"hidden ring"} if len(present) < len(RING_COLOURS) else set()
    for ring in present:
        peg, holder = facts.ring_on(ring), facts.holder(ring)
        kind = "base" if peg is None else "own peg" if peg == ring else "grey peg" if peg in GREY_PEGS else "colour peg"
        found.add(f"ring on {kind}" if holder is None else f"held, on {kind}")
        arms = {a for a, r in facts.reachable_rings if r == ring}
        found.add(f"ring reached by {_count(arms)}")
        if peg is not None:
            peg_arms = {a for a, p in facts.reachable_pegs if p == peg}
            if arms != peg_arms:
                found.add("ring on a peg reached otherwise than its peg")
        if ring not in facts.goal_rings():
            found.add("ring outside the goal")
    for peg in PEG_NAMES:
        found.add(f"peg reached by {_count({a for a, p in facts.reachable_pegs if p == peg})}")
    held = {a for a, _ in facts.in_hand}
    if facts.closed_grippers - held:
        found.add("closed gripper, nothing held")
    if facts.distances:
        found.add("distances")
    if not facts.reachable_rings and not facts.reachable_pegs:
        found.add("nothing reachable")
    return frozenset(found)


def _count(arms: set) -> str:
    return {0: "no arm", 1: "one arm", 2: "both arms"}[len(arms)]

"""Admissible bounds on the plan horizon, computed from sensed facts alone.

Lower bound: each ring needs a fixed minimum number of actions whatever the other rings do
(0 when on its own peg; move + grasp to pick it up, +1 to extract it from a peg, + move to peg
+ release when the picking arm reaches its peg, else the 5 actions of a hand-over: move to the
centre, the other arm's grasp, release, move to peg, release). In sequential mode the
horizon is at least the sum; in parallel mode at least the longest per-ring chain, half the
sum (two arms), the work forced on each single arm, and the time the unavoidable hand-overs
take one after the other (:func:`handover_bound`).

Upper bound: a search bound, not a theorem. Every ring can be moved at most twice (once to
a free grey peg, once home), each time with at most 8 actions; a plan that needs more is
reported as "no plan within the bound".
"""

from __future__ import annotations

import math

from autosurg.world import ARMS, SensedFacts, other_arm

_PICK = 2  # move(A,ring,C), grasp(A,ring,C)
_DIRECT = 2  # move(A,peg,C), release(A)
_GIVE = 2  # the giver's share of a hand-over: move(A,center), release(A)
_TAKE = 3  # the receiver's share: grasp(B,ring,C), move(B,peg,C), release(B)


def ring_costs(facts: SensedFacts) -> dict[str, dict[str, tuple[int, int]]]:
    """Minimum actions per ring, for each arm that could start on it.

    Returns
    -------
    costs : ring colour -> {arm: (actions of that arm, actions of the other arm)} when
        ``arm`` handles the ring first; ``{"-": (0, 0)}`` for a ring already on its own peg;
        an empty mapping for a ring that no plan can place (no arm reaches its peg).
    """
    costs: dict[str, dict[str, tuple[int, int]]] = {}
    peg_reach = {arm: {p for a, p in facts.reachable_pegs if a == arm} for arm in ARMS}
    for ring in facts.goal_rings():
        peg = facts.ring_on(ring)
        holder = facts.holder(ring)
        if peg == ring and holder is None:
            costs[ring] = {"-": (0, 0)}
            continue
        start = (0 if holder is not None else _PICK) + (1 if peg is not None else 0)
        starters = [holder] if holder is not None else sorted(a for a, r in facts.reachable_rings if r == ring)
        per_arm = {}
        for arm in starters:
            if ring in peg_reach[arm]:
                per_arm[arm] = (start + _DIRECT, 0)
            elif ring in peg_reach[other_arm(arm)]:
                per_arm[arm] = (start + _GIVE, _TAKE)
        costs[ring] = per_arm
    return costs


def lower_bound(facts: SensedFacts, parallel: bool) -> int:
    """Admissible lower bound on the horizon (see the module docstring)."""
    costs = ring_costs(facts)
    best = {ring: min(sum(v) for v in c.values()) for ring, c in costs.items() if c}
    total = sum(best.values())
    if not parallel:
        return total
    # Work that only one arm can do: rings with a single possible starting arm.
    load = dict.fromkeys(ARMS, 0)
    for per_arm in costs.values():
        if len(per_arm) == 1 and "-" not in per_arm:
            (arm, (own, other)), = per_arm.items()
            load[arm] += own
            load[other_arm(arm)] += other
    return max([math.ceil(total / 2), *best.values(), *load.values(), handover_bound(facts, costs)], default=0)


def handover_bound(facts: SensedFacts, costs: dict[str, dict[str, tuple[int, int]]] | None = None) -> int:
    """Parallel-mode bound from the hand-overs that no plan can avoid.

    A hand-over window (move to the centre, the other arm's grasp, the release) occupies
    both arms, so windows never overlap. Between two windows in the same direction the
    receiver must first place the ring it took (2 steps); when the direction changes it must
    also pick its own ring (4 steps). Before the first window the giver picks its ring; after
    the last the receiver places it (2 steps). This holds only when no peg is reachable by
    both arms (a ring could otherwise change sides through a peg instead of a hand-over).
    """
    costs = ring_costs(facts) if costs is None else costs
    shared_pegs = {p for a, p in facts.reachable_pegs if (other_arm(a), p) in facts.reachable_pegs}
    if shared_pegs:
        return 0
    forced = {ring: next(iter(c)) for ring, c in costs.items() if c and "-" not in c and all(v[1] > 0 for v in c.values())}
    if not forced or any(len(costs[r]) > 1 for r in forced):
        return 0
    n = len(forced)
    givers = set(forced.values())
    before_first = min(costs[r][a][0] - _GIVE for r, a in forced.items())
    gaps = 2 * (n - 1) + (2 if len(givers) == 2 else 0)
    return before_first + 3 * n + gaps + 2


def upper_bound(facts: SensedFacts) -> int:
    """Search bound on the horizon (see the module docstring)."""
    moving = [r for r, c in ring_costs(facts).items() if "-" not in c]
    return 16 * len(moving) + 2 * len(ARMS)


def unplaceable_rings(facts: SensedFacts) -> list[str]:
    """Rings of the goal that no plan can place, with the reason in :func:`explain_unplaceable`."""
    return [ring for ring, c in ring_costs(facts).items() if not c]


def explain_unplaceable(facts: SensedFacts, ring: str) -> str:
    """One sentence on why ``ring`` cannot be placed on its peg."""
    peg_arms = sorted(a for a, p in facts.reachable_pegs if p == ring)
    if not peg_arms:
        return f"ring {ring} cannot be placed: no arm reaches peg {ring} (no reachable(_,peg,{ring}) fact)."
    holder = facts.holder(ring)
    if holder is not None:
        return f"ring {ring} cannot be placed: it is in {holder}'s hand and neither arm can take it to peg {ring}."
    return f"ring {ring} cannot be placed: no arm that reaches it can bring it to peg {ring}."

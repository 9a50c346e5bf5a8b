"""Admissible bounds on the plan horizon, computed from sensed facts alone.

The per-ring minima come from the reference model (:func:`autosurg.reasoning.costs.need` on the
sensed state): no number of actions is written twice. Every action is an action of at most one
ring, so in sequential mode the horizon is at least the sum of the rings' fewest actions. In
parallel mode it is at least the largest of: half that sum (two arms), each ring's fewest steps,
the fewest actions each arm must take (summed over the rings, the minimum over each ring's
routes of that arm's share), and the time the unavoidable hand-overs take one after the other
(:func:`handover_bound`).

No upper bound is needed: whether any plan exists is decided by exhaustive search of the
reference model (:mod:`~autosurg.reasoning.feasibility`).
"""

from __future__ import annotations

import math

from autosurg.world import ARMS, SensedFacts

from .costs import RingNeed, handover_chain, need
from .model import Problem


def ring_needs(facts: SensedFacts) -> dict[str, RingNeed | None]:
    """Goal ring -> its minima in the sensed state (None: no plan can bring it home)."""
    problem = Problem.from_facts(facts)
    return {ring: need(problem, problem.initial, ring) for ring in facts.goal_rings()}


def lower_bound(facts: SensedFacts, parallel: bool) -> int:
    """Admissible lower bound on the horizon (see the module docstring)."""
    needs = [n for n in ring_needs(facts).values() if n is not None]
    total = sum(n.actions for n in needs)
    if not parallel:
        return total
    loads = [sum(n.work[arm] for n in needs) for arm in range(len(ARMS))]
    return max([math.ceil(total / 2), *(n.steps for n in needs), *loads, handover_bound(facts)], default=0)


def handover_bound(facts: SensedFacts) -> int:
    """Parallel-mode bound from the hand-overs no plan can avoid
    (:func:`autosurg.reasoning.costs.handover_chain` on the sensed state)."""
    problem = Problem.from_facts(facts)
    return handover_chain(problem, problem.initial)


def unplaceable_rings(facts: SensedFacts) -> list[str]:
    """Rings of the goal that no plan can place, with the reason in :func:`explain_unplaceable`."""
    return [ring for ring, n in ring_needs(facts).items() if n is None]


def explain_unplaceable(facts: SensedFacts, ring: str) -> str:
    """One sentence on why ``ring`` cannot be placed on its peg."""
    peg_arms = sorted(a for a, p in facts.reachable_pegs if p == ring)
    if not peg_arms:
        return f"ring {ring} cannot be placed: no arm reaches peg {ring} (no reachable(_,peg,{ring}) fact)."
    holder = facts.holder(ring)
    if holder is not None:
        return f"ring {ring} cannot be placed: it is in {holder}'s hand and neither arm can take it to peg {ring}."
    return f"ring {ring} cannot be placed: no arm that reaches it can bring it to peg {ring}."

"""When a planned action may start: the dependency rule between the actions of a plan.

The plan's steps are the contract. In sequential mode (at most one action per step) every
action waits for the one before it: one planned action at a time, as planned. In parallel
mode an action of step t for arm A may start as soon as the actions it depends on are done,
without waiting for the rest of step t - 1 (a slower arm's unrelated work). Action Y depends
on every action X of an earlier step that shares with it

* an arm: the arms an action moves (``move(A,center)`` moves both: the free arm goes to the
  ring at the hand-over point), so each arm still does its actions in the plan's order;
* a ring: the one it names, or the one its arm holds (``move(A,peg,P)``, ``move(A,center)``,
  ``release(A)``), so a hand-over's grasp waits for the ring to be at the centre and the
  release waits for the other arm's grasp;
* a peg: the one it names (``move(A,peg,P)``), the one the ring it extracts or approaches
  sits on, or the one it releases a ring onto, so a peg is freed before a ring goes there.

Who holds what and which ring sits on which peg are replayed from the sensed facts through
the plan, so the rule does not rely on how the planner words its explanations. An action
the replay does not understand depends on everything before it. Actions of the same step
never depend on each other: the planner allows them together.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from autosurg.world import other_arm


@dataclass
class Uses:
    """What one action touches: arms, rings and pegs (names); ``unknown`` when the replay
    could not tell (the action then depends on every earlier one)."""

    arms: set[str] = field(default_factory=set)
    rings: set[str] = field(default_factory=set)
    pegs: set[str] = field(default_factory=set)
    unknown: bool = False

    def shares(self, other: Uses) -> bool:
        return bool(self.arms & other.arms or self.rings & other.rings or self.pegs & other.pegs)


def _args(atom: str) -> list[str]:
    return atom[atom.index("(") + 1 : -1].split(",") if "(" in atom and atom.endswith(")") else []


def replay_uses(actions: list[Any], facts: Iterable[str]) -> list[Uses]:
    """What each action of a plan (``reasoning.Action``, ordered by step) touches, replaying
    ``in_hand``, ``on`` and the arms' positions from the sensed ``facts`` (ASP atoms)."""
    holding: dict[str, str | None] = {}
    ring_peg: dict[str, str | None] = {}
    at_peg: dict[str, str | None] = {}
    for fact in facts:
        a = _args(fact)
        if fact.startswith("in_hand(") and len(a) == 3:
            holding[a[0]] = a[2]
        elif fact.startswith("on(") and len(a) == 4:
            ring_peg[a[1]] = a[3]
    out: list[Uses] = []
    for act in actions:
        arm, kind, args = act.arm, act.kind, _args(act.atom)
        use = Uses(arms={arm})
        held = holding.get(arm)
        if kind in ("move_ring", "grasp", "extract") and len(args) == 3:
            ring = args[2]
            use.rings.add(ring)
            on_peg = ring_peg.get(ring)
            if on_peg:
                use.pegs.add(on_peg)
            if kind == "grasp":
                holding[arm] = ring
            elif kind == "extract":
                ring_peg[ring] = None
            at_peg[arm] = None
        elif kind == "move_peg" and len(args) == 3 and held:
            use.rings.add(held)
            use.pegs.add(args[2])
            at_peg[arm] = args[2]
        elif kind == "move_center" and held:
            use.arms.add(other_arm(arm))
            use.rings.add(held)
            at_peg[arm] = at_peg[other_arm(arm)] = None
        elif kind == "release" and held:
            use.rings.add(held)
            over = at_peg.get(arm)
            if over and not any(r == held for a, r in holding.items() if a != arm):
                use.pegs.add(over)
                ring_peg[held] = over
            holding[arm] = None
        else:
            use.unknown = True
        out.append(use)
    return out


def dependencies(actions: list[Any], mode: str, facts: Iterable[str] = ()) -> list[set[int]]:
    """For each action of a plan (ordered by step), the indices of the earlier-step actions
    it must wait for (module docstring); ``mode`` "sequential" chains every action."""
    deps: list[set[int]] = []
    if mode == "sequential":
        return [{j for j in range(i) if actions[j].step < a.step} for i, a in enumerate(actions)]
    uses = replay_uses(actions, facts)
    for i, (a, ua) in enumerate(zip(actions, uses, strict=True)):
        deps.append(
            {j for j in range(i) if actions[j].step < a.step and (ua.unknown or uses[j].unknown or ua.shares(uses[j]))}
        )
    return deps


__all__ = ["Uses", "dependencies", "replay_uses"]

"""Readable explanations of plans, in the paper's vocabulary.

The encoding's internal fluent terms (``holds(F,T)``) are spelled as the paper's atoms, and
each action is explained by the preconditions that held before it (``pre/2``, ``pren/2`` of
the encoding) and by the change it made to the inertial fluents.
"""

from __future__ import annotations

from collections import defaultdict

import clingo

from .plan import Action

INERTIAL = ("at", "in_hand", "closed", "on")

CONSTRAINTS = {
    "grasp_closed": "a ring cannot be grasped by an arm with a closed gripper",
    "move_on_peg": "a ring on a peg cannot be moved before extraction",
    "occupied_peg": "a ring cannot be placed on an occupied peg",
}


def spell(term: clingo.Symbol, state: set[clingo.Symbol] | None = None) -> str:
    """The paper's spelling of an internal fluent term.

    Derived fluents (``holding``, ``held``, ``on_peg``) are resolved to the fact behind them
    when the ``state`` (fluent terms holding at that time) is given.
    """
    name, args = term.name, term.arguments
    if name == "at":
        where = args[1]
        if where.name in ("ring", "peg"):
            return f"at({args[0]},{where.name},{where.arguments[0]})"
        return f"at({args[0]},{where})"
    if name == "reach":
        where = args[1]
        return f"reachable({args[0]},{where.name},{where.arguments[0]})"
    if name == "in_hand":
        return f"in_hand({args[0]},ring,{args[1]})"
    if name == "closed":
        return f"closed_gripper({args[0]})"
    if name == "on":
        return f"on(ring,{args[0]},peg,{args[1]})"
    if state is not None:
        for fluent in sorted(state):
            if name == "holding" and fluent.name == "in_hand" and fluent.arguments[0] == args[0]:
                return spell(fluent)
            if name == "held" and fluent.name == "in_hand" and fluent.arguments[1] == args[0]:
                return spell(fluent)
            if name == "on_peg" and fluent.name == "on" and fluent.arguments[0] == args[0]:
                return spell(fluent)
    return str(term)


def build_actions(
    symbols: list[clingo.Symbol],
    horizon: int,
    pre: dict[clingo.Symbol, list[clingo.Symbol]],
    pren: dict[clingo.Symbol, list[clingo.Symbol]],
) -> list[Action]:
    """Actions of a model with what enabled them and what they changed.

    Parameters
    ----------
    symbols : shown atoms of the model (``occurs/2`` and ``holds/2``)
    horizon : last step to read
    pre, pren : action term -> positive / negative precondition fluent terms
    """
    state: dict[int, set[clingo.Symbol]] = defaultdict(set)
    occurs: list[tuple[int, clingo.Symbol]] = []
    for sym in symbols:
        if sym.name == "holds":
            state[sym.arguments[1].number].add(sym.arguments[0])
        elif sym.name == "occurs" and sym.arguments[1].number <= horizon:
            occurs.append((sym.arguments[1].number, sym.arguments[0]))
    actions = []
    for t, term in sorted(occurs, key=lambda o: (o[0], str(o[1].arguments[0]), str(o[1]))):
        before, after = state[t - 1], state[t]
        enabled = [spell(f, before) for f in pre.get(term, [])]
        # Of the negative preconditions only the gripper state reads as a sensed fact.
        enabled += [f"not {spell(f)}" for f in pren.get(term, []) if f.name == "closed"]
        gained = sorted(spell(f) for f in after - before if f.name in INERTIAL)
        lost = sorted(spell(f) for f in before - after if f.name in INERTIAL)
        actions.append(Action(t, str(term.arguments[0]), str(term), tuple(enabled), tuple(gained), tuple(lost)))
    return actions


def describe_action(action: Action) -> str:
    """One sentence: the action, what enabled it and what it achieves."""
    parts = [f"step {action.step}: {action.atom}"]
    if action.enabled_by:
        parts.append(f"enabled by {', '.join(action.enabled_by)}")
    effects = []
    for fact in action.achieves:
        goal = fact.startswith("on(ring,") and fact.split(",")[1] == fact.split(",")[3].rstrip(")")
        effects.append(fact + (" (goal)" if goal else ""))
    effects += [f"no longer {fact}" for fact in action.ends if not fact.startswith("at(")]
    if effects:
        parts.append(f"achieves {', '.join(effects)}")
    return "; ".join(parts) + "."

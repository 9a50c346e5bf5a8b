"""Readable explanations of plans, in the paper's vocabulary.

The encoding's shown atoms (flat, e.g. ``move_ring(psm1,red,3)``) are spelled as the paper's
atoms, and each action is explained by the preconditions that held before it (``pre/2``,
``pren/2`` of the encoding) and by the change it made to the inertial fluents.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence

import clingo

from .plan import Action

CONSTRAINTS = {
    "grasp_closed": "a ring cannot be grasped by an arm with a closed gripper",
    "move_on_peg": "a ring on a peg cannot be moved before extraction",
    "occupied_peg": "a ring cannot be placed on an occupied peg",
}

# The shown atoms of the encoding (flat, time last) in the paper's spelling, from their
# arguments without the time step.
ACTION_SPELLING = {
    "move_ring": "move({0},ring,{1})", "move_peg": "move({0},peg,{1})", "move_center": "move({0},center)",
    "grasp": "grasp({0},ring,{1})", "extract": "extract({0},ring,{1})", "release": "release({0})",
}
FLUENT_SPELLING = {
    "at_ring": "at({0},ring,{1})", "at_peg": "at({0},peg,{1})", "at_center": "at({0},center)",
    "hand": "in_hand({0},ring,{1})", "closed": "closed_gripper({0})", "on": "on(ring,{0},peg,{1})",
}
# Derived fluents of the precondition table: whether a spelled fact makes one hold for its
# argument (an arm for holding, a ring for held and on_peg).
DERIVED = {
    "holding": lambda arg, fact: fact.startswith(f"in_hand({arg},ring,"),
    "held": lambda arg, fact: fact.startswith("in_hand(") and fact.endswith(f",ring,{arg})"),
    "on_peg": lambda arg, fact: fact.startswith(f"on(ring,{arg},peg,"),
}


def _split_top(text: str) -> list[str]:
    """Arguments of a term string, split at the commas outside parentheses."""
    parts, depth, start = [], 0, 0
    for k, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    parts.append(text[start:])
    return parts


def spell(term: str) -> str:
    """The paper's spelling of a fluent term of the precondition table (``pre/2``, ``pren/2``),
    e.g. ``reach(psm1,ring(red))`` -> ``reachable(psm1,ring,red)``."""
    name, _, inner = term[:-1].partition("(")
    args = _split_top(inner)
    if name in ("at", "reach"):
        verb = "at" if name == "at" else "reachable"
        where = args[1].rstrip(")").replace("(", ",")
        return f"{verb}({args[0]},{where})"
    if name == "in_hand":
        return f"in_hand({args[0]},ring,{args[1]})"
    if name == "closed":
        return f"closed_gripper({args[0]})"
    if name == "on":
        return f"on(ring,{args[0]},peg,{args[1]})"
    return term


def precondition_table(pre: list[str], pren: list[str]) -> dict[str, list[str]]:
    """Action atom -> what the explanation lists as enabling it, in the paper's spelling.

    ``pre`` and ``pren`` are the encoding's ``pre/2`` and ``pren/2`` atoms as strings. A
    derived fluent (``holding``, ``held``, ``on_peg``) is kept as ``"?name:arg"`` and resolved
    against the state by :func:`build_actions`. Of the negative preconditions only the gripper
    state reads as a sensed fact.
    """
    table: dict[str, list[str]] = {}
    for negative, atoms in ((False, pre), (True, pren)):
        for atom in atoms:
            action, fluent = _split_top(atom[atom.index("(") + 1:-1])
            name = fluent.partition("(")[0]
            if negative:
                if name == "closed":
                    table.setdefault(action, []).append(f"not {spell(fluent)}")
            elif name in DERIVED:
                table.setdefault(action, []).append(f"?{name}:{fluent[len(name) + 1:-1]}")
            else:
                table.setdefault(action, []).append(spell(fluent))
    return table


def _resolve(text: str, state: set[str]) -> str:
    if not text.startswith("?"):
        return text
    name, arg = text[1:].split(":")
    for fact in sorted(state):
        if DERIVED[name](arg, fact):
            return fact
    return f"{name}({arg})"


def build_actions(symbols: list[clingo.Symbol], horizon: int, table: Mapping[str, Sequence[str]]) -> list[Action]:
    """Actions of a model with what enabled them and what they changed.

    Parameters
    ----------
    symbols : shown atoms of the model (flat actions and fluents, time step last)
    horizon : last step to read
    table : :func:`precondition_table` of the encoding
    """
    state: dict[int, set[str]] = defaultdict(set)
    occurs: list[tuple[int, str, str]] = []
    for sym in symbols:
        text = str(sym)
        name, _, inner = text[:-1].partition("(")
        *args, step = inner.split(",")
        t = int(step)
        if name in ACTION_SPELLING:
            if t <= horizon:
                occurs.append((t, args[0], ACTION_SPELLING[name].format(*args)))
        else:
            state[t].add(FLUENT_SPELLING[name].format(*args))
    actions = []
    for t, arm, atom in sorted(occurs):
        before, after = state[t - 1], state[t]
        enabled = [_resolve(text, before) for text in table.get(atom, [])]
        actions.append(Action(t, arm, atom, tuple(enabled), tuple(sorted(after - before)), tuple(sorted(before - after))))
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

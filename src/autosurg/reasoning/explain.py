"""Readable explanations of plans, in the paper's vocabulary, built from clingo symbols.

The encoding's shown atoms are flat, time step last (``move_ring(psm1,red,3)``,
``hand(psm1,red,3)``); they are read by name and arguments, never by parsing their text. An
action is identified by its step and atom. It is explained by the preconditions that held
before it (the table ``pre/2``, ``pren/2`` of ``domain.lp``, resolved against the state before
the step) and by the changes its step made to the inertial fluents that are its own: a change
of an arm's location, hand or gripper belongs to that arm's action (or, when that arm did
nothing, to the other arm's hand-over approach, which moved it), a ring landing on or leaving
a peg to the action of the arm that released or extracted it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence

import clingo

from autosurg.world import SensedFacts

from .model import atom as spell_action
from .plan import Action

CONSTRAINTS = {
    "grasp_closed": "a ring cannot be grasped by an arm with a closed gripper",
    "move_on_peg": "a ring on a peg cannot be moved before extraction",
    "occupied_peg": "a ring cannot be placed on an occupied peg",
}

Fact = tuple  # (fluent name, arguments as strings), e.g. ("hand", ("psm1", "red"))
Key = tuple  # an action as the reference model writes it, e.g. ("move_ring", "psm1", "red")

# The encoding's flat actions (arguments without the time step) as model actions.
_ACTIONS = {"move_ring": 2, "move_peg": 2, "move_center": 1, "grasp": 2, "extract": 2, "release": 1}
# The shown inertial fluents in the paper's spelling.
_SPELLING = {
    "at_ring": "at({0},ring,{1})",
    "at_peg": "at({0},peg,{1})",
    "at_center": "at({0},center)",
    "hand": "in_hand({0},ring,{1})",
    "closed": "closed_gripper({0})",
    "on": "on(ring,{0},peg,{1})",
}
_ARM_FLUENTS = ("at_ring", "at_peg", "at_center", "hand", "closed")


def spell(fact: Fact) -> str:
    """The paper's spelling of a shown fluent, e.g. ``("hand", ("psm1", "red"))`` ->
    ``in_hand(psm1,ring,red)``."""
    return _SPELLING[fact[0]].format(*fact[1])


def _names(symbol: clingo.Symbol) -> tuple[str, ...]:
    return tuple(arg.name for arg in symbol.arguments)


def action_key(term: clingo.Symbol) -> Key:
    """The model action of a ``pre/2`` action term (``move(A,ring,C)``, ``move(A,center)``,
    ``grasp(A,ring,C)``, ``extract(A,ring,C)``, ``release(A)``)."""
    args = _names(term)
    if term.name == "move":
        return ("move_center", args[0], None) if args[1] == "center" else (f"move_{args[1]}", args[0], args[2])
    return (term.name, args[0], args[2] if len(args) == 3 else None)


def precondition_table(
    pre: Iterable[clingo.Symbol], pren: Iterable[clingo.Symbol]
) -> dict[Key, list[tuple[bool, clingo.Symbol]]]:
    """Action -> its conditions (negated?, condition term), from the encoding's ``pre/2``
    (must hold) and ``pren/2`` (must not hold) atoms."""
    table: dict[Key, list[tuple[bool, clingo.Symbol]]] = defaultdict(list)
    for negated, atoms in ((False, pre), (True, pren)):
        for sym in atoms:
            action, condition = sym.arguments
            table[action_key(action)].append((negated, condition))
    return dict(table)


class _Timeline:
    """The shown fluents of a model, per time step, with which rings have been moved."""

    def __init__(self, fluents: dict[int, set[Fact]], grasped: dict[str, int]) -> None:
        self.fluents = fluents
        self.grasped = grasped  # ring -> first step it was grasped (0: held at the start)

    def moved(self, ring: str, t: int) -> bool:
        return ring in self.grasped and self.grasped[ring] <= t

    def find(self, t: int, name: str, **fixed: str) -> list[tuple[str, ...]]:
        """Arguments of the fluents ``name`` at ``t`` whose positions match ``fixed``
        (``first``/``second`` argument)."""
        want = {0: fixed.get("first"), 1: fixed.get("second")}
        return sorted(
            args for n, args in self.fluents[t] if n == name and all(v is None or args[i] == v for i, v in want.items())
        )


def _resolve(negated: bool, condition: clingo.Symbol, t: int, line: _Timeline) -> list[str]:
    """The facts that make ``condition`` (a term of ``pre/2``) hold before step ``t + 1``."""
    name, args = condition.name, condition.arguments
    if negated:  # only the gripper reads as a sensed fact
        return [f"not closed_gripper({args[0].name})"] if name == "closed" else []
    if name == "reach":
        arm, target = args[0].name, args[1]
        obj = target.arguments[0].name
        if target.name == "peg":
            return [f"reachable({arm},peg,{obj})"]
        if not line.moved(obj, t):
            return [f"reachable({arm},ring,{obj})"]
        return [f"on(ring,{obj},peg,{p})" for _, p in line.find(t, "on", first=obj)] + [
            f"reachable({arm},peg,{p})" for _, p in line.find(t, "on", first=obj)
        ]
    if name == "holding":
        return [f"in_hand({a},ring,{c})" for a, c in line.find(t, "hand", first=args[0].name)]
    if name == "at":
        where = args[1]
        return [f"at({args[0].name},{where.name},{where.arguments[0].name})"]
    if name == "in_hand":
        return [f"in_hand({args[0].name},ring,{args[1].name})"]
    if name == "on_peg":
        return [f"on(ring,{c},peg,{p})" for c, p in line.find(t, "on", first=args[0].name)]
    if name == "closed":
        return [f"closed_gripper({args[0].name})"]
    return [str(condition)]  # a condition this reader does not know: cited as the encoding writes it


def _owner(fact: Fact, step: list[tuple[str, Key]], before: set[Fact]) -> int:
    """Index in ``step`` of the action whose effect the changed ``fact`` is."""
    arms = [key[1] for _, key in step]
    name, args = fact
    if name in _ARM_FLUENTS:
        if args[0] in arms:
            return arms.index(args[0])
        return next((i for i, (_, k) in enumerate(step) if k[0] == "move_center"), 0)
    ring = args[0]  # on(ring, peg): released or extracted
    for i, (_, key) in enumerate(step):
        if key[0] == "extract" and key[2] == ring:
            return i
        if key[0] == "release" and ("hand", (key[1], ring)) in before:
            return i
    return 0


def build_actions(
    symbols: Sequence[clingo.Symbol], horizon: int, table: Mapping[Key, Sequence[tuple[bool, clingo.Symbol]]]
) -> list[Action]:
    """The actions of a model, each with what enabled it and what it changed.

    Parameters
    ----------
    symbols : shown atoms of the model (flat actions and fluents, time step last)
    horizon : last step to read
    table : :func:`precondition_table` of the encoding
    """
    fluents: dict[int, set[Fact]] = defaultdict(set)
    steps: dict[int, list[tuple[str, Key]]] = defaultdict(list)
    grasped: dict[str, int] = {}
    # the arguments are a few constants and time steps, repeated over hundreds of atoms: a
    # symbol's name or number is read through clingo's C API once, then looked up by the symbol
    names_of: dict[clingo.Symbol, str] = {}
    steps_of: dict[clingo.Symbol, int] = {}

    def name(arg: clingo.Symbol) -> str:
        if arg not in names_of:
            names_of[arg] = arg.name
        return names_of[arg]

    for sym in symbols:
        *args, time = sym.arguments
        if time not in steps_of:
            steps_of[time] = time.number
        t = steps_of[time]
        names = tuple(name(a) for a in args)
        kind = sym.name
        if kind in _ACTIONS:
            key = (kind, names[0], names[1] if len(names) > 1 else None)
            if t <= horizon:
                steps[t].append((names[0], key))
            if kind == "grasp":
                grasped[names[1]] = min(grasped.get(names[1], t), t)
        elif kind in _SPELLING:
            fluents[t].add((kind, names))
            if kind == "hand" and t == 0:
                grasped[names[1]] = 0
    line = _Timeline(fluents, grasped)
    actions = []
    for t in sorted(steps):
        step = sorted(steps[t])
        before, after = fluents[t - 1], fluents[t]
        achieved: list[list[str]] = [[] for _ in step]
        ended: list[list[str]] = [[] for _ in step]
        for fact in after - before:
            achieved[_owner(fact, step, before)].append(spell(fact))
        for fact in before - after:
            ended[_owner(fact, step, before)].append(spell(fact))
        for i, (arm, key) in enumerate(step):
            enabled = [f for negated, cond in table.get(key, ()) for f in _resolve(negated, cond, t - 1, line)]
            actions.append(
                Action(t, arm, spell_action(key), tuple(enabled), tuple(sorted(achieved[i])), tuple(sorted(ended[i])))
            )
    return actions


def core_sentence(facts: SensedFacts, rings: list[str], constraints: list[str]) -> str:
    """The sentence for a conflict: rings no plan brings home together, and the constraints
    without which one could (see :func:`autosurg.reasoning.feasibility.conflict`)."""
    rules = [CONSTRAINTS[c] for c in constraints]
    many = len(rings) != 1
    sentence = f"Placing ring{'s' if many else ''} {', '.join(rings) or '(none)'} on {'their pegs' if many else 'its peg'} is impossible"
    return sentence + (f" because {' and '.join(rules)}." if rules else " whatever the constraints.")


def describe_action(action: Action) -> str:
    """One sentence: the action, what enabled it and what it achieves."""
    parts = [f"step {action.step}: {action.atom}"]
    if action.enabled_by:
        parts.append(f"enabled by {', '.join(action.enabled_by)}")
    effects = []
    for fact in action.achieves:
        home = fact.startswith("on(ring,") and fact.split(",")[1] == fact.split(",")[3].rstrip(")")
        effects.append(fact + (" (goal)" if home else ""))
    effects += [f"no longer {fact}" for fact in action.ends if not fact.startswith("at(")]
    if effects:
        parts.append(f"achieves {', '.join(effects)}")
    return "; ".join(parts) + "."

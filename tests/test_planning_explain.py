"""Explanations: built from clingo symbols, one per (step, atom), each action with its own
preconditions and effects, checked against the reference model's replay."""

from __future__ import annotations

import pytest

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.reasoning.explain import build_actions, precondition_table
from autosurg.reasoning.model import Problem, apply, fluents, parse_atom
from autosurg.reasoning.planner import preconditions_for
from autosurg.reasoning.search import replay
from autosurg.world import load_scenario


class _Symbol:
    """A stand-in for clingo.Symbol that has names and arguments but no text: an explanation
    read from ``str(symbol)`` fails on it."""

    def __init__(self, name: str, *args: _Symbol | int | str) -> None:
        self.name = name
        self.arguments = [
            a if isinstance(a, _Symbol) else _Number(a) if isinstance(a, int) else _Symbol(a) for a in args
        ]

    def __str__(self) -> str:
        raise AssertionError("the explanation parsed a symbol's text")

    __repr__ = __str__


class _Number(_Symbol):
    def __init__(self, number: int) -> None:
        self.name, self.arguments, self.number = "", [], number


def test_actions_are_read_from_symbol_arguments() -> None:
    # grasp of a ring on a peg, then its extraction: psm1 at red, red on grey1 (the table of a's objects)
    table = preconditions_for(("red", "yellow"), ("red", "blue", "yellow", "green", "grey1"))
    symbols = [
        _Symbol("at_ring", "psm1", "red", 0),
        _Symbol("on", "red", "grey1", 0),
        _Symbol("grasp", "psm1", "red", 1),
        _Symbol("at_ring", "psm1", "red", 1),
        _Symbol("on", "red", "grey1", 1),
        _Symbol("hand", "psm1", "red", 1),
        _Symbol("closed", "psm1", 1),
        _Symbol("extract", "psm1", "red", 2),
        _Symbol("at_ring", "psm1", "red", 2),
        _Symbol("hand", "psm1", "red", 2),
        _Symbol("closed", "psm1", 2),
    ]
    grasp, extract = build_actions(symbols, 2, table)  # type: ignore[arg-type]  # duck-typed stand-ins for Symbol
    assert (grasp.step, grasp.atom, grasp.kind, grasp.args) == (
        1,
        "grasp(psm1,ring,red)",
        "grasp",
        ("psm1", "ring", "red"),
    )
    assert set(grasp.enabled_by) == {"at(psm1,ring,red)", "not closed_gripper(psm1)"}
    assert set(grasp.achieves) == {"in_hand(psm1,ring,red)", "closed_gripper(psm1)"} and grasp.ends == ()
    assert set(extract.enabled_by) == {"in_hand(psm1,ring,red)", "on(ring,red,peg,grey1)"}
    assert extract.ends == ("on(ring,red,peg,grey1)",) and extract.achieves == ()


def test_the_precondition_table_is_read_from_symbols() -> None:
    table = preconditions_for(("red",), ("red", "grey1"))
    assert set(table) >= {("move_ring", "psm1", "red"), ("move_center", "psm2", None), ("release", "psm1", None)}
    assert [c.name for negated, c in table[("grasp", "psm2", "red")]] == ["at", "closed"]
    assert precondition_table([], []) == {}


@pytest.mark.parametrize("name,mode", [("a", "sequential"), ("a", "parallel"), ("c", "parallel"), ("b", "sequential")])
def test_every_action_is_explained_by_its_own_step(name: str, mode: str) -> None:
    # scenario a's plan releases psm1 twice (red home, then yellow into psm2's hand); in
    # parallel mode two actions share a step: each keeps its own preconditions and effects
    facts = facts_from_scenario(load_scenario(name))
    result = TaskPlanner().plan(facts, mode)
    problem = Problem.from_facts(facts)
    errors, states = replay(
        problem, [(a.step, a.arm, a.atom) for a in result.actions], result.horizon, mode == "parallel"
    )
    assert errors == []
    sensed = {a for a in facts.to_atoms() if a.startswith("reachable(")}
    for action in result.actions:
        before = states[action.step - 1]
        alone = apply(before, (parse_atom(action.atom),))  # this action's own effects
        assert set(action.achieves) == fluents(alone) - fluents(before), action
        assert set(action.ends) == fluents(before) - fluents(alone), action
        for fact in action.enabled_by:
            if fact.startswith("not "):
                assert fact[4:] not in fluents(before), (action, fact)
            else:
                assert fact in fluents(before) | sensed, (action, fact)
    if name == "a" and mode == "sequential":
        # the same atom twice, each with its own effects (whichever ring the plan takes first)
        released = {
            f.split(",")[2].rstrip(")"): a
            for a in result.actions
            if a.atom == "release(psm1)"
            for f in a.ends
            if f.startswith("in_hand(psm1,ring,")
        }
        assert sorted(released) == ["red", "yellow"]
        assert released["red"].achieves == ("on(ring,red,peg,red)",)
        assert released["yellow"].achieves == ()

"""The reference model against the encoding it checks, and its per-ring costs against search.

* the fast successor function equals the rules as written (``Problem.checked_successors``);
* ``domain.lp`` takes the model's steps to the model's states and refuses the steps the model
  refuses, on random walks from random facts;
* ``bound.lp``'s need/span equal the model's per-ring minima on the states of those walks;
* the minima are admissible (a lower bound on the distance to the goal of every reachable
  state) and, summed, fall by at most one per sequential step (what ``shortest.lp`` relies on).

Generators: :func:`autosurg.reasoning.generate.random_facts` (every pattern of the format).
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Sequence

import clingo
import pytest

from autosurg.reasoning.costs import RingNeed, handover_chain, need
from autosurg.reasoning.generate import random_facts
from autosurg.reasoning.model import CONSTRAINTS, Problem, State, apply, fluents
from autosurg.reasoning.planner import encoding_text, objects_program, sensed_externals, sensed_objects
from autosurg.reasoning.search import SearchLimit, distances_to_goal, successors
from autosurg.world import ARMS, PEG_NAMES, RING_COLOURS, SensedFacts

ACTION_SIGNATURES = (
    ("move_ring", 3),
    ("move_peg", 3),
    ("move_center", 2),
    ("grasp", 3),
    ("extract", 3),
    ("release", 2),
)


def _walk(problem: Problem, rng: random.Random, parallel: bool, length: int) -> list[tuple]:
    """Random steps from the initial state (fewer when a state has no successor)."""
    steps, s = [], problem.initial
    for _ in range(length):
        options = list(successors(problem, s, parallel))
        if not options:
            break
        step, s = rng.choice(options)
        steps.append(step)
    return steps


def test_fast_successors_match_the_rules_as_written() -> None:
    rng = random.Random(3)
    for _ in range(60):
        problem = Problem.from_facts(random_facts(rng, 3))
        problem = dataclasses.replace(problem, enforce=frozenset(rng.sample(CONSTRAINTS, rng.choice([3, 3, 2, 1, 0]))))
        seen = [problem.initial]
        for _ in range(80):
            s = rng.choice(seen)
            for parallel in (False, True):
                assert sorted(successors(problem, s, parallel)) == sorted(problem.checked_successors(s, parallel))
            options = list(successors(problem, s, True))
            if options:
                seen.append(rng.choice(options)[1])


class _AspReplay:
    """``domain.lp`` + ``bound.lp`` for facts, horizon ``horizon``, every step's actions fixed
    by assumptions."""

    def __init__(self, facts: SensedFacts, horizon: int, parallel: bool) -> None:
        sensed_rings, sensed_pegs = sensed_objects(facts)
        rings = tuple(r for r in RING_COLOURS if r in sensed_rings)
        pegs = tuple(p for p in PEG_NAMES if p in sensed_pegs)
        self.ctl = clingo.Control(["--warn=none"])
        self.ctl.add(
            "base",
            [],
            encoding_text(("domain.lp", "bound.lp"))
            + "\n#program base.\n"
            + objects_program(rings, pegs)
            + "\n#show need/3. #show span/3. #show window/4. #show first/2. #show turn/2. #show shared_peg/0.",
        )
        parts: list[tuple[str, list[clingo.Symbol]]] = [("base", [])]
        for t in range(0, horizon + 1):
            parts += [("step", [clingo.Number(t)])] if t else []
            parts += [(name, [clingo.Number(t)]) for name in ("state", "bound_state", "bound_parallel")]
        self.ctl.ground(parts)
        F = clingo.Function
        true = sensed_externals(facts, parallel, optimize=False)
        true |= {F("goal", [F(r)]) for r in rings} | {F("enforce", [F(c)]) for c in CONSTRAINTS}
        for atom in self.ctl.symbolic_atoms:
            if atom.is_external:
                self.ctl.assign_external(atom.symbol, atom.symbol in true)
        self.actions = [
            a.symbol for name, arity in ACTION_SIGNATURES for a in self.ctl.symbolic_atoms.by_signature(name, arity)
        ]

    def solve(self, steps: list[tuple]) -> list[clingo.Symbol] | None:
        chosen = set()
        for t, step in enumerate(steps, 1):
            for kind, arm, obj in step:
                args = [clingo.Function(arm)] + ([clingo.Function(obj)] if obj is not None else []) + [clingo.Number(t)]
                chosen.add(clingo.Function(kind, args))
        if not chosen <= set(self.actions):
            return None  # an action the program does not even ground cannot be taken
        assumptions = [(a, a in chosen) for a in self.actions if a.arguments[-1].number <= len(steps)]
        found: list = []
        self.ctl.solve(assumptions=assumptions, on_model=lambda m: found.append(m.symbols(shown=True)))
        return found[0] if found else None


def _needs(problem: Problem, s: State) -> list[RingNeed]:
    """need() of every goal ring in ``s``; every one must have a route (the state is on a path to the goal)."""
    needs = [need(problem, s, r) for r in problem.goal]
    known = [n for n in needs if n is not None]
    assert len(known) == len(needs), s
    return known


def _asp_chain(symbols: Sequence[clingo.Symbol], t: int, shared_peg: bool) -> int:
    """bound.lp's hand-over chain at ``t``: first + turn + the sum of (window + 2)."""
    windows = [x.arguments[3].number for x in symbols if x.name == "window" and x.arguments[1].number == t]
    if shared_peg or not windows:
        return 0
    first = next(x.arguments[1].number for x in symbols if x.name == "first" and x.arguments[0].number == t)
    turn = next(x.arguments[1].number for x in symbols if x.name == "turn" and x.arguments[0].number == t)
    return first + turn + sum(w + 2 for w in windows)


def _spelled(symbols: Sequence[clingo.Symbol], t: int) -> set[str]:
    spell = {
        "at_ring": "at({},ring,{})",
        "at_peg": "at({},peg,{})",
        "at_center": "at({},center)",
        "hand": "in_hand({},ring,{})",
        "closed": "closed_gripper({})",
        "on": "on(ring,{},peg,{})",
    }
    return {
        spell[s.name].format(*(a.name for a in s.arguments[:-1]))
        for s in symbols
        if s.name in spell and s.arguments[-1].number == t
    }


@pytest.mark.parametrize("seed", range(6))
def test_domain_lp_and_bound_lp_follow_the_model_on_random_walks(seed: int) -> None:
    rng = random.Random(seed)
    for _ in range(6):
        facts = random_facts(rng, 3)
        problem = Problem.from_facts(facts)
        parallel = rng.random() < 0.5
        steps = _walk(problem, rng, parallel, 10)
        asp = _AspReplay(facts, len(steps), parallel)
        symbols = asp.solve(steps)
        assert symbols is not None, f"domain.lp refuses the model's steps {steps} from {facts.to_atoms()}"
        s = problem.initial
        values = {
            (x.name, x.arguments[0].name, x.arguments[1].number): x.arguments[2].number
            for x in symbols
            if x.name in ("need", "span")
        }
        shared_peg = any(x.name == "shared_peg" for x in symbols)
        for t in range(len(steps) + 1):
            if t:
                s = apply(s, steps[t - 1])
            assert _spelled(symbols, t) == fluents(s), (facts.to_atoms(), steps[:t])
            for ring in problem.goal:
                n = need(problem, s, ring)
                assert values[("need", ring, t)] == (99 if n is None else n.actions), (
                    facts.to_atoms(),
                    steps[:t],
                    ring,
                )
                assert values[("span", ring, t)] == (99 if n is None else n.steps), (facts.to_atoms(), steps[:t], ring)
            assert _asp_chain(symbols, t, shared_peg) == handover_chain(problem, s), (facts.to_atoms(), steps[:t])
        # a step the model refuses, after the walk, is refused by domain.lp too
        candidates = [(a,) for i in range(len(ARMS)) for a in problem.candidates(i)]
        refused = [c for c in candidates if problem.step_errors(s, c, parallel)]
        if refused:
            bad = rng.choice(refused)
            assert _AspReplay(facts, len(steps) + 1, parallel).solve(steps + [bad]) is None, (
                facts.to_atoms(),
                steps,
                bad,
            )


@pytest.mark.parametrize("seed", range(4))
def test_ring_minima_are_admissible_and_fall_by_at_most_one_per_action(seed: int) -> None:
    rng = random.Random(100 + seed)
    checked = 0
    while checked < 12:
        facts = random_facts(rng, 2)
        problem = Problem.from_facts(facts)
        try:
            seq, par = distances_to_goal(problem, False, 20_000), distances_to_goal(problem, True, 20_000)
        except SearchLimit:
            continue
        checked += 1
        for s, d in seq.items():
            needs = _needs(problem, s)
            total = sum(n.actions for n in needs)
            assert total <= d, (facts.to_atoms(), s)
            for _, n in successors(problem, s, False):
                if n in seq:
                    assert total - sum(m.actions for m in _needs(problem, n)) <= 1, (facts.to_atoms(), s, n)
        for s, d in par.items():
            needs = _needs(problem, s)
            assert math.ceil(sum(n.actions for n in needs) / 2) <= d and max([n.steps for n in needs], default=0) <= d
            assert handover_chain(problem, s) <= d, (facts.to_atoms(), s)

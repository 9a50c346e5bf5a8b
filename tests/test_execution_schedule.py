"""The dependency rule keeps the plan's meaning: every order of execution it allows is a
valid plan by the reference model of the domain (autosurg.reasoning.model), and it does allow more
than the plan's step order (an arm goes on without waiting for the other's unrelated work)."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.awareness.scenario_facts import facts_from_scenario
from autosurg.campaign import random_scenario
from autosurg.execution.schedule import dependencies
from autosurg.reasoning import TaskPlanner
from autosurg.reasoning.model import Problem, apply, parse_atom
from autosurg.world import load_scenario

BUILT_INS = ("a", "a-transfer", "b", "c", "complete")
#: Random scenarios whose parallel plans have work for both arms (rings on wrong pegs, held
#: rings, hand-overs, the centre strip); hidden rings are left out by the generator's facts.
RANDOM_SEEDS = (1, 2, 4, 5, 7, 11)


def random_orders(deps: list[set[int]], rng: np.random.Generator, n: int) -> list[list[int]]:
    """``n`` random orders of the actions in which each comes after all it depends on."""
    orders = []
    for _ in range(n):
        done: list[int] = []
        left = set(range(len(deps)))
        while left:
            ready = sorted(i for i in left if deps[i] <= set(done))
            pick = int(rng.choice(ready))
            done.append(pick)
            left.remove(pick)
        orders.append(done)
    return orders


def replay_errors(facts, actions, order) -> list[str]:
    """The model's verdict on running ``actions`` one at a time in ``order``."""
    problem = Problem.from_facts(facts)
    s, errs = problem.initial, []
    for i in order:
        step = (parse_atom(actions[i].atom),)
        errs += problem.step_errors(s, step, parallel=True)
        s = apply(s, step)
    if not problem.is_goal(s):
        errs.append("goal not reached")
    return errs


def scenarios():
    for name in BUILT_INS:
        yield name, load_scenario(name)
    for seed in RANDOM_SEEDS:
        yield f"random-{seed}", random_scenario(seed)


@pytest.mark.parametrize("name,scenario", list(scenarios()), ids=[n for n, _ in scenarios()])
def test_every_order_the_dependency_rule_allows_is_a_valid_plan(name, scenario):
    facts = facts_from_scenario(scenario)
    planner = TaskPlanner()
    rng = np.random.default_rng(0)
    for mode in ("parallel", "sequential"):
        result = planner.plan(facts, mode, False, 60)
        assert result.status == "plan", result.explanation
        acts = result.actions
        deps = dependencies(acts, mode, facts.to_atoms())
        for order in random_orders(deps, rng, 30):
            errs = replay_errors(facts, acts, order)
            assert not errs, f"{mode} order {[acts[i].atom for i in order]}: {errs}"
        if mode == "sequential":  # one planned action at a time, in the plan's order
            assert all(deps[i] == set(range(i)) for i in range(len(acts)))


def test_an_arm_goes_on_without_waiting_for_the_others_unrelated_work():
    # complete, parallel (whatever shortest plan the planner returns): some action of one arm
    # starts without waiting for an earlier step's action of the other arm; at every hand-over
    # move(A,center) waits for everything the free arm did before (it is moved to the ring),
    # the free arm's grasp waits for that move and the giver's release waits for that grasp
    facts = facts_from_scenario(load_scenario("complete"))
    acts = TaskPlanner().plan(facts, "parallel", False, 60).actions
    deps = dependencies(acts, "parallel", facts.to_atoms())
    assert any(
        i not in deps[j] for j, b in enumerate(acts) for i, a in enumerate(acts) if a.step < b.step and a.arm != b.arm
    )
    handovers = [h for h, a in enumerate(acts) if a.atom.endswith(",center)")]
    assert len(handovers) >= 2
    for h in handovers:
        giver = acts[h].arm
        free = "psm2" if giver == "psm1" else "psm1"
        assert {i for i, a in enumerate(acts[:h]) if a.arm == free and a.step < acts[h].step} <= deps[h]
        grasp = next(i for i in range(h + 1, len(acts)) if acts[i].arm == free)
        release = next(i for i in range(h + 1, len(acts)) if acts[i].arm == giver)
        assert acts[grasp].atom.startswith(f"grasp({free},") and h in deps[grasp]
        assert acts[release].atom == f"release({giver})" and grasp in deps[release]


#: A grey peg on the centre line (both arms reach it): PSM1 frees it, PSM2 then uses it.
SHARED_PEG = """\
name: shared-peg
description: the grey1 peg stands on the centre line; the red ring sits on it
arms: {psm1: left, psm2: right}
pegs:
  red: [-0.065, 0.035]
  blue: [-0.065, -0.035]
  green: [0.065, 0.035]
  yellow: [0.065, -0.035]
  grey1: [0.0, 0.045]
  grey2: [-0.03, -0.045]
  grey3: [0.03, 0.045]
  grey4: [0.03, -0.045]
rings:
  red: {peg: grey1}
  green: {base: [0.045, 0.012]}
planning: {mode: parallel, optimize: false}
"""
#: A valid (not shortest) parallel plan in which PSM2 parks the green ring on grey1 once
#: PSM1 has extracted red from it; only the peg links PSM2's move to PSM1's extraction.
SHARED_PEG_PLAN = [
    (1, "psm1", "move(psm1,ring,red)"),
    (1, "psm2", "move(psm2,ring,green)"),
    (2, "psm1", "grasp(psm1,ring,red)"),
    (2, "psm2", "grasp(psm2,ring,green)"),
    (3, "psm1", "extract(psm1,ring,red)"),
    (4, "psm1", "move(psm1,peg,red)"),
    (4, "psm2", "move(psm2,peg,grey1)"),
    (5, "psm1", "release(psm1)"),
    (5, "psm2", "release(psm2)"),
    (6, "psm2", "move(psm2,ring,green)"),
    (7, "psm2", "grasp(psm2,ring,green)"),
    (8, "psm2", "extract(psm2,ring,green)"),
    (9, "psm2", "move(psm2,peg,green)"),
    (10, "psm2", "release(psm2)"),
]


def test_a_peg_is_freed_before_the_other_arm_puts_a_ring_on_it():
    from autosurg.reasoning.plan import Action
    from autosurg.world import parse_scenario
    from plan_model import check_plan

    facts = facts_from_scenario(parse_scenario(SHARED_PEG, source="shared-peg"))
    acts = [Action(step, arm, atom) for step, arm, atom in SHARED_PEG_PLAN]
    assert check_plan(facts, [{"step": a.step, "arm": a.arm, "atom": a.atom} for a in acts], 10, parallel=True) == []
    deps = dependencies(acts, "parallel", facts.to_atoms())
    park, extract = 6, 4
    assert acts[park].atom == "move(psm2,peg,grey1)" and acts[extract].atom == "extract(psm1,ring,red)"
    assert extract in deps[park]
    for order in random_orders(deps, np.random.default_rng(1), 30):
        assert not replay_errors(facts, acts, order)
    # the order the rule forbids is indeed wrong: green lands on grey1 while red is still on it
    early = [0, 1, 2, 3, 6, 8, 4, 5, 7, 9, 10, 11, 12, 13]
    assert any("occupied" in e for e in replay_errors(facts, acts, early))

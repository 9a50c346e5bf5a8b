"""The task planner against an independent plan checker and breadth-first search."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner, lower_bound
from autosurg.world import ARMS, GREY_PEGS, InconsistentFactsError, RING_COLOURS, SensedFacts, load_scenario, parse_scenario

from plan_model import bfs_horizon, canonical_form_errors, check_plan

# Horizons worked out by hand from the paper's domain (DESIGN.md): a hand-over costs 7
# actions, a direct placement 4, an extraction 1 more.
EXPECTED = {
    ("a", "sequential"): 12,  # red: 4 + extract; yellow: hand-over 7
    ("a-transfer", "sequential"): 11,  # red: hand-over 7; blue: 4
    ("b", "sequential"): 15,  # red to a grey peg (5), blue home (5), red home (5)
    ("c", "sequential"): 16,
    ("c", "parallel"): 8,
    ("complete", "sequential"): 28,
}


@pytest.fixture(scope="module")
def planner() -> TaskPlanner:
    return TaskPlanner(timeout=30)


def _json_actions(result) -> list[dict]:
    return [a.to_json() for a in result.actions]


@pytest.mark.parametrize("name,mode", sorted(EXPECTED))
def test_builtin_scenarios_plan_to_the_expected_horizon(planner, name, mode):
    facts = facts_from_scenario(load_scenario(name))
    result = planner.plan(facts, mode)
    assert result.status == "plan" and result.optimal
    assert result.horizon == EXPECTED[(name, mode)]
    assert check_plan(facts, _json_actions(result), result.horizon, mode == "parallel") == []
    assert canonical_form_errors(facts, _json_actions(result)) == []
    assert len(result.explanation) == len(result.actions) + 2


def test_parallel_finishes_sooner_than_sequential_in_c(planner):
    facts = facts_from_scenario(load_scenario("c"))
    seq, par = planner.plan(facts, "sequential"), planner.plan(facts, "parallel")
    assert par.horizon < seq.horizon
    steps_with_two = {a.step for a in par.actions if sum(b.step == a.step for b in par.actions) == 2}
    assert steps_with_two, "both arms should act in the same step"


def test_scenario_b_uses_a_grey_peg_and_leaves_green_alone(planner):
    facts = facts_from_scenario(load_scenario("b"))
    result = planner.plan(facts)
    assert not any("green" in a.atom for a in result.actions)
    assert any(a.atom.startswith("move(") and ",peg,grey" in a.atom for a in result.actions)


def test_optimisation_takes_the_closest_ring_first(planner):
    facts = facts_from_scenario(load_scenario("a"))
    assert facts.distance("psm1", "red") < facts.distance("psm1", "yellow")
    result = planner.plan(facts, optimize=True)
    first = next(a for a in result.actions if a.kind == "move_ring")
    assert first.atom == "move(psm1,ring,red)" and result.cost == 0
    assert any(line.startswith("Optimisation") and "(optimal)" in line for line in result.explanation)
    # Swap the distances: now yellow must come first, with the same horizon.
    swapped = SensedFacts(facts.reachable_rings, facts.reachable_pegs, facts.on, facts.in_hand,
                          facts.closed_grippers, (("psm1", "red", 90), ("psm1", "yellow", 40)))
    result = planner.plan(swapped, optimize=True)
    assert next(a for a in result.actions if a.kind == "move_ring").atom == "move(psm1,ring,yellow)"
    assert result.horizon == 12


def test_paper_figure_5_sequence_after_the_yellow_ring_fell(planner):
    # Re-plan of the paper's Fig. 5e: red is home, the yellow ring fell back on PSM1's side.
    facts = facts_from_scenario(load_scenario("a"))
    fallen = SensedFacts(facts.reachable_rings | {("psm1", "red")}, facts.reachable_pegs, (("red", "red"),), (), frozenset(), ())
    result = planner.plan(fallen)
    assert [a.atom for a in result.actions] == [
        "move(psm1,ring,yellow)", "grasp(psm1,ring,yellow)", "move(psm1,center)", "grasp(psm2,ring,yellow)",
        "release(psm1)", "move(psm2,peg,yellow)", "release(psm2)",
    ]


def test_replan_reuses_the_grounded_steps(planner):
    facts = facts_from_scenario(load_scenario("complete"))
    planner.plan(facts)
    grounded = set(planner._parts)
    moved = SensedFacts.from_atoms([a for a in facts.to_atoms() if "ring,red" not in a] + ["reachable(psm1,ring,red)"])
    result = planner.plan(moved)
    # nothing grounded again: only the goal and bound checks of the new horizon are added
    assert grounded <= planner._parts and planner._parts - grounded <= {("check", 25), ("check_sequential", 25)}
    assert result.horizon == 25  # red no longer needs a hand-over: 28 - 7 + 4
    assert check_plan(moved, _json_actions(result), result.horizon, False) == []


def test_a_ring_that_appears_later_is_planned_for():
    planner = TaskPlanner()
    first = facts_from_scenario(parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: hidden\n"))
    assert planner.plan(first).horizon == 4
    seen = facts_from_scenario(parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: {base: [0.05, 0.0]}\n"))
    result = planner.plan(seen)  # blue is new to the program: it is rebuilt for both rings
    assert result.horizon == 11 and check_plan(seen, _json_actions(result), 11, False) == []
    assert planner.plan(first).horizon == 4  # and the old facts still plan on the new program


def test_a_plan_of_lower_bound_length_comes_from_the_program_without_free_pegs():
    planner = TaskPlanner()
    facts = facts_from_scenario(load_scenario("complete"))
    result = planner.plan(facts)
    assert result.horizon == lower_bound(facts, parallel=False) == 28 and result.optimal
    assert not set(GREY_PEGS) & set(planner._pegs)  # the four free grey pegs were left out
    assert check_plan(facts, _json_actions(result), result.horizon, False) == []


def test_when_a_free_peg_is_needed_the_full_program_finds_the_shortest_plan():
    # Each arm holds the ring only the other arm can place, both grippers closed: no hand-over
    # can start until one ring is parked on a grey peg, so the lower bound (10) is not reached.
    facts = SensedFacts.from_atoms([
        "in_hand(psm1,ring,green)", "in_hand(psm2,ring,red)", "closed_gripper(psm1)", "closed_gripper(psm2)",
        "reachable(psm1,peg,red)", "reachable(psm1,peg,grey1)", "reachable(psm2,peg,green)", "reachable(psm2,peg,grey3)",
    ])
    planner = TaskPlanner()
    result = planner.plan(facts)
    assert result.lower_bound == 10 and result.horizon == bfs_horizon(facts, parallel=False) == 15
    assert {"grey1", "grey3"} <= set(planner._pegs)
    assert check_plan(facts, _json_actions(result), result.horizon, False) == []
    assert any(a.atom in ("move(psm1,peg,grey1)", "move(psm2,peg,grey3)") for a in result.actions)


def test_a_hidden_ring_is_not_part_of_the_goal(planner):
    scenario = parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: hidden\n")
    result = planner.plan(facts_from_scenario(scenario))
    assert result.horizon == 4 and all("blue" not in a.atom for a in result.actions)


def test_nothing_to_do_is_an_empty_plan(planner):
    scenario = parse_scenario("rings:\n  red: {peg: red}\n")
    result = planner.plan(facts_from_scenario(scenario))
    assert result.status == "plan" and result.horizon == 0 and result.actions == []


def test_unreachable_peg_is_explained(planner):
    scenario = parse_scenario("pegs: {red: [-0.06, 0.03], blue: [-0.06, -0.03]}\nrings:\n  green: {base: [-0.04, 0.0]}\n")
    result = planner.plan(facts_from_scenario(scenario))
    assert result.status == "unsatisfiable"
    assert any("no arm reaches peg green" in line for line in result.explanation)


def test_blocked_peg_is_explained_by_the_core(planner):
    # The blue ring sits on the red peg where no arm can take it (not reachable): the red ring
    # can never go home, and the core names the goal and the occupied-peg constraint.
    facts = SensedFacts.from_atoms([
        "reachable(psm1,ring,red)", "on(ring,blue,peg,red)",
        *[f"reachable(psm1,peg,{p})" for p in ("red", "blue", "grey1", "grey2")],
        *[f"reachable(psm2,peg,{p})" for p in ("green", "yellow", "grey3", "grey4")],
    ])
    result = planner.plan(facts)
    assert result.status == "unsatisfiable" and not result.optimal
    assert bfs_horizon(facts, parallel=False) is None
    assert result.core[0] == "Placing ring red on its peg is impossible because a ring cannot be placed on an occupied peg."
    assert any("peg red holds ring blue" in line for line in result.explanation)


def test_two_rings_on_each_others_pegs_are_swapped_through_a_hand_over(planner):
    # Only psm1 reaches both pegs and there is no grey peg: psm2's hand is the buffer.
    scenario = parse_scenario("pegs: {red: [-0.06, 0.03], blue: [-0.06, -0.03]}\nrings:\n  red: {peg: blue}\n  blue: {peg: red}\n")
    facts = facts_from_scenario(scenario)
    result = planner.plan(facts)
    assert result.status == "plan" and any(a.kind == "move_center" for a in result.actions)
    assert result.horizon == bfs_horizon(facts, parallel=False)


def test_timeout_is_reported_not_hung():
    facts = facts_from_scenario(load_scenario("complete"))
    result = TaskPlanner().plan(facts, "parallel", timeout=0.02)
    assert result.status == "timeout" and not result.optimal
    assert any(line.startswith("timeout") for line in result.explanation)


@pytest.mark.parametrize("atoms,needle", [
    (["in_hand(psm1,ring,red)", "in_hand(psm2,ring,red)", "closed_gripper(psm1)", "closed_gripper(psm2)"], "two hands"),
    (["on(ring,red,peg,grey1)", "on(ring,red,peg,blue)"], "two pegs"),
    (["on(ring,red,peg,grey1)", "on(ring,blue,peg,grey1)"], "holds two rings"),
    (["reachable(psm1,ring,purple)"], "unknown ring colour"),
    (["reachable(psm3,peg,red)"], "unknown arm"),
    (["in_hand(psm1,ring,red)"], r"needs closed_gripper\(psm1\)"),
    (["distance(psm1,ring,red,3)", "distance(psm1,ring,red,4)"], "twice"),
])
def test_inconsistent_facts_are_refused_before_solving(planner, atoms, needle):
    with pytest.raises(InconsistentFactsError, match=needle):
        planner.plan(SensedFacts.from_atoms(atoms))


# ---------------------------------------------------------------- random scenarios
LEFT_PEGS = ["red", "blue", "grey1", "grey2"]


@st.composite
def random_facts(draw, max_rings: int = 2, any_reach: bool = False):
    """Valid sensed facts: rings on the base, on a peg or in a hand.

    By default each peg is reached by the arm of its side and a ring on the base by one arm;
    with ``any_reach`` each peg and each ring on the base is reached by no arm, one or both.
    A ring on a peg is reached by the arms that reach the peg.
    """
    reach = st.sampled_from([(), ("psm1",), ("psm2",), ARMS])
    all_pegs = list(RING_COLOURS) + list(GREY_PEGS)
    if any_reach:
        pegs = {(a, p) for p in all_pegs for a in draw(reach)}
    else:
        pegs = {("psm1" if p in LEFT_PEGS else "psm2", p) for p in all_pegs}
    rings = draw(st.lists(st.sampled_from(RING_COLOURS), min_size=1, max_size=max_rings, unique=True))
    free_pegs, free_arms = list(all_pegs), list(ARMS)
    rr, on, hand, dist = set(), [], [], []
    for ring in rings:
        where = draw(st.sampled_from(["base", "peg", "hand"] if free_arms else ["base", "peg"]))
        if where == "hand":
            arm = draw(st.sampled_from(free_arms))
            free_arms.remove(arm)
            hand.append((arm, ring))
            continue
        if where == "peg":
            peg = draw(st.sampled_from(free_pegs))
            free_pegs.remove(peg)
            on.append((ring, peg))
            arms = [a for a in ARMS if (a, peg) in pegs]
        else:
            arms = list(draw(reach)) if any_reach else [draw(st.sampled_from(ARMS))]
        for arm in arms:
            rr.add((arm, ring))
            dist.append((arm, ring, draw(st.integers(20, 120))))
    return SensedFacts(frozenset(rr), frozenset(pegs), tuple(on), tuple(hand), frozenset(a for a, _ in hand), tuple(dist))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(facts=random_facts(max_rings=3), optimize=st.booleans())
def test_random_sequential_plans_pass_the_checker(planner, facts, optimize):
    result = planner.plan(facts, "sequential", optimize)
    assert result.status == "plan"
    assert check_plan(facts, _json_actions(result), result.horizon, False) == []
    assert canonical_form_errors(facts, _json_actions(result)) == []


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(facts=random_facts(max_rings=2))
def test_random_sequential_horizon_equals_breadth_first_search(planner, facts):
    result = planner.plan(facts, "sequential")
    assert result.horizon == bfs_horizon(facts, parallel=False)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(facts=random_facts(max_rings=2))
def test_random_parallel_plans_pass_the_checker_and_match_search(planner, facts):
    result = planner.plan(facts, "parallel")
    assert result.status == "plan"
    assert check_plan(facts, _json_actions(result), result.horizon, True) == []
    shortest = bfs_horizon(facts, parallel=True)
    assert result.horizon == shortest
    assert lower_bound(facts, True) <= shortest and lower_bound(facts, False) <= bfs_horizon(facts, parallel=False)


@pytest.mark.parametrize("name", ["a", "a-transfer"])
def test_two_ring_paper_scenarios_in_parallel_match_search(planner, name):
    # a: the arm that hands the yellow ring over may not leave while psm2 grasps it
    facts = facts_from_scenario(load_scenario(name))
    result = planner.plan(facts, "parallel")
    assert check_plan(facts, _json_actions(result), result.horizon, True) == []
    assert result.horizon == bfs_horizon(facts, parallel=True)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(facts=random_facts(any_reach=True), mode=st.sampled_from(["sequential", "parallel"]), optimize=st.booleans(),
       fresh=st.booleans())
def test_random_reachability_plans_match_search(planner, facts, mode, optimize, fresh):
    # Pegs or rings reached by both arms or by none, on the shared planner or a fresh one (the
    # first try without free pegs, then the full program).
    result = (TaskPlanner(timeout=30) if fresh else planner).plan(facts, mode, optimize)
    shortest = bfs_horizon(facts, parallel=mode == "parallel")
    if shortest is None:
        assert result.status == "unsatisfiable"
    else:
        assert result.status == "plan" and result.horizon == shortest
        assert check_plan(facts, _json_actions(result), result.horizon, mode == "parallel") == []
        assert canonical_form_errors(facts, _json_actions(result)) == []


def test_switching_to_parallel_grounds_the_bound_at_every_step():
    # sequential mode checks the bound at every third step only; a parallel call on the same
    # program adds the missing checkpoints and plans as a fresh planner does
    facts = facts_from_scenario(load_scenario("complete"))
    planner = TaskPlanner()
    sequential = planner.plan(facts)
    assert ("bound_state", 1) not in planner._parts and ("bound_state", 3) in planner._parts
    parallel = planner.plan(facts, mode="parallel")
    assert all(("bound_state", t) in planner._parts for t in range(parallel.horizon + 1))
    assert parallel.horizon == TaskPlanner().plan(facts, mode="parallel").horizon
    assert check_plan(facts, _json_actions(parallel), parallel.horizon, True) == []
    assert planner.plan(facts).horizon == sequential.horizon == 28


def test_the_canonical_form_check_flags_a_move_not_followed_by_its_action():
    facts = facts_from_scenario(load_scenario("a-transfer"))
    steps = ["move(psm1,ring,blue)", "move(psm1,ring,red)", "grasp(psm1,ring,red)", "release(psm1)"]
    actions = [{"step": t, "arm": "psm1", "atom": atom} for t, atom in enumerate(steps, 1)]
    errors = canonical_form_errors(facts, actions)
    assert errors[0] == "step 2: move(psm1,ring,red) where grasp(psm1,ring,blue) was due"
    assert errors[1] == "step 4: release(psm1) where an action carrying the ring was due"
    handover = ["move(psm1,ring,blue)", "grasp(psm1,ring,blue)", "move(psm1,center)"]
    actions = [{"step": t, "arm": "psm1", "atom": atom} for t, atom in enumerate(handover, 1)]
    assert canonical_form_errors(facts, actions) == [
        "the plan ends with psm1's release(psm1) still due", "the plan ends with psm2's grasp(psm2,ring,blue) still due"]

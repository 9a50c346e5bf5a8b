"""The task planner against an independent plan checker and breadth-first search."""

from __future__ import annotations

from typing import Any

import pytest

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import PlanResult, TaskPlanner, lower_bound
from autosurg.world import GREY_PEGS, InconsistentFactsError, SensedFacts, load_scenario, parse_scenario
from plan_model import bfs_horizon, check_plan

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


def _json_actions(result: PlanResult) -> list[dict[str, Any]]:
    return [a.to_json() for a in result.actions]


@pytest.mark.parametrize("name,mode", sorted(EXPECTED))
def test_builtin_scenarios_plan_to_the_expected_horizon(planner: TaskPlanner, name: str, mode: str) -> None:
    facts = facts_from_scenario(load_scenario(name))
    result = planner.plan(facts, mode)
    assert result.status == "plan" and result.optimal
    assert result.horizon == EXPECTED[(name, mode)]
    assert check_plan(facts, _json_actions(result), result.horizon, mode == "parallel") == []
    assert result.lower_bound <= result.horizon
    if name != "complete":  # its state space is too large for the breadth-first search
        assert result.horizon == bfs_horizon(facts, mode == "parallel")
    assert len(result.explanation) == len(result.actions) + 2


def test_parallel_finishes_sooner_than_sequential_in_c(planner: TaskPlanner) -> None:
    facts = facts_from_scenario(load_scenario("c"))
    seq, par = planner.plan(facts, "sequential"), planner.plan(facts, "parallel")
    assert par.horizon < seq.horizon
    steps_with_two = {a.step for a in par.actions if sum(b.step == a.step for b in par.actions) == 2}
    assert steps_with_two, "both arms should act in the same step"


def test_scenario_b_uses_a_grey_peg_and_leaves_green_alone(planner: TaskPlanner) -> None:
    facts = facts_from_scenario(load_scenario("b"))
    result = planner.plan(facts)
    assert not any("green" in a.atom for a in result.actions)
    assert any(a.atom.startswith("move(") and ",peg,grey" in a.atom for a in result.actions)


def test_optimisation_takes_the_closest_ring_first(planner: TaskPlanner) -> None:
    facts = facts_from_scenario(load_scenario("a"))
    near, far = facts.distance("psm1", "red"), facts.distance("psm1", "yellow")
    assert near is not None and far is not None and near < far
    result = planner.plan(facts, optimize=True)
    first = next(a for a in result.actions if a.kind == "move_ring")
    assert first.atom == "move(psm1,ring,red)" and result.cost == 0
    assert any(line.startswith("Optimisation") and "(optimal)" in line for line in result.explanation)
    # Swap the distances: now yellow must come first, with the same horizon.
    swapped = SensedFacts(
        facts.reachable_rings,
        facts.reachable_pegs,
        facts.on,
        facts.in_hand,
        facts.closed_grippers,
        (("psm1", "red", 90), ("psm1", "yellow", 40)),
    )
    result = planner.plan(swapped, optimize=True)
    assert next(a for a in result.actions if a.kind == "move_ring").atom == "move(psm1,ring,yellow)"
    assert result.horizon == 12


def test_paper_figure_5_sequence_after_the_yellow_ring_fell(planner: TaskPlanner) -> None:
    # Re-plan of the paper's Fig. 5e: red is home, the yellow ring fell back on PSM1's side.
    facts = facts_from_scenario(load_scenario("a"))
    fallen = SensedFacts(
        facts.reachable_rings | {("psm1", "red")}, facts.reachable_pegs, (("red", "red"),), (), frozenset(), ()
    )
    result = planner.plan(fallen)
    assert [a.atom for a in result.actions] == [
        "move(psm1,ring,yellow)",
        "grasp(psm1,ring,yellow)",
        "move(psm1,center)",
        "grasp(psm2,ring,yellow)",
        "release(psm1)",
        "move(psm2,peg,yellow)",
        "release(psm2)",
    ]


def test_replan_reuses_the_grounded_steps(planner: TaskPlanner) -> None:
    facts = facts_from_scenario(load_scenario("complete"))
    planner.plan(facts)
    grounded = set(planner._parts)
    moved = SensedFacts.from_atoms([a for a in facts.to_atoms() if "ring,red" not in a] + ["reachable(psm1,ring,red)"])
    result = planner.plan(moved)
    # nothing grounded again: only the goal and bound checks of the new horizon are added
    assert grounded <= planner._parts and planner._parts - grounded <= {("check", 25), ("check_sequential", 25)}
    assert result.horizon == 25  # red no longer needs a hand-over: 28 - 7 + 4
    assert check_plan(moved, _json_actions(result), result.horizon, False) == []


def test_a_ring_that_appears_later_is_planned_for() -> None:
    planner = TaskPlanner()
    first = facts_from_scenario(parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: hidden\n"))
    assert planner.plan(first).horizon == 4
    seen = facts_from_scenario(parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: {base: [0.05, 0.0]}\n"))
    result = planner.plan(seen)  # blue is new to the program: it is rebuilt for both rings
    assert result.horizon == 11 and check_plan(seen, _json_actions(result), 11, False) == []
    assert planner.plan(first).horizon == 4  # and the old facts still plan on the new program


def test_a_plan_of_lower_bound_length_comes_from_the_program_without_free_pegs() -> None:
    planner = TaskPlanner()
    facts = facts_from_scenario(load_scenario("complete"))
    result = planner.plan(facts)
    assert result.horizon == lower_bound(facts, parallel=False) == 28 and result.optimal
    assert not set(GREY_PEGS) & set(planner._pegs)  # the four free grey pegs were left out
    assert check_plan(facts, _json_actions(result), result.horizon, False) == []


def test_when_a_free_peg_is_needed_the_full_program_finds_the_shortest_plan() -> None:
    # Each arm holds the ring only the other arm can place, both grippers closed: no hand-over
    # can start until one ring is parked on a grey peg, so the lower bound (10) is not reached.
    facts = SensedFacts.from_atoms(
        [
            "in_hand(psm1,ring,green)",
            "in_hand(psm2,ring,red)",
            "closed_gripper(psm1)",
            "closed_gripper(psm2)",
            "reachable(psm1,peg,red)",
            "reachable(psm1,peg,grey1)",
            "reachable(psm2,peg,green)",
            "reachable(psm2,peg,grey3)",
        ]
    )
    planner = TaskPlanner()
    result = planner.plan(facts)
    assert result.lower_bound == 10 and result.horizon == bfs_horizon(facts, parallel=False) == 15
    assert {"grey1", "grey3"} <= set(planner._pegs)
    assert check_plan(facts, _json_actions(result), result.horizon, False) == []
    assert any(a.atom in ("move(psm1,peg,grey1)", "move(psm2,peg,grey3)") for a in result.actions)


def test_a_hidden_ring_is_not_part_of_the_goal(planner: TaskPlanner) -> None:
    scenario = parse_scenario("rings:\n  red: {base: [-0.05, 0.0]}\n  blue: hidden\n")
    result = planner.plan(facts_from_scenario(scenario))
    assert result.horizon == 4 and all("blue" not in a.atom for a in result.actions)


def test_nothing_to_do_is_an_empty_plan(planner: TaskPlanner) -> None:
    scenario = parse_scenario("rings:\n  red: {peg: red}\n")
    result = planner.plan(facts_from_scenario(scenario))
    assert result.status == "plan" and result.horizon == 0 and result.actions == []


def test_unreachable_peg_is_explained(planner: TaskPlanner) -> None:
    # a peg no arm reaches comes from sensing (the arms' IK), never from a valid scenario file
    facts = SensedFacts.from_atoms(
        [
            "reachable(psm1,ring,green)",
            *[f"reachable(psm1,peg,{p})" for p in ("red", "blue", "grey1", "grey2")],
            *[f"reachable(psm2,peg,{p})" for p in ("yellow", "grey3", "grey4")],
        ]
    )
    result = planner.plan(facts)
    assert result.status == "unsatisfiable"
    assert any("no arm reaches peg green" in line for line in result.explanation)


def test_blocked_peg_is_explained_by_the_core(planner: TaskPlanner) -> None:
    # The blue ring sits on the red peg where no arm can take it (not reachable): the red ring
    # can never go home, and the core names the goal and the occupied-peg constraint.
    facts = SensedFacts.from_atoms(
        [
            "reachable(psm1,ring,red)",
            "on(ring,blue,peg,red)",
            *[f"reachable(psm1,peg,{p})" for p in ("red", "blue", "grey1", "grey2")],
            *[f"reachable(psm2,peg,{p})" for p in ("green", "yellow", "grey3", "grey4")],
        ]
    )
    result = planner.plan(facts)
    assert result.status == "unsatisfiable" and not result.optimal
    assert bfs_horizon(facts, parallel=False) is None
    assert (
        result.core[0]
        == "Placing ring red on its peg is impossible because a ring cannot be placed on an occupied peg."
    )
    assert any("peg red holds ring blue" in line for line in result.explanation)


def test_two_rings_on_each_others_pegs_are_swapped_through_a_hand_over(planner: TaskPlanner) -> None:
    # Only psm1 reaches both pegs and there is no grey peg: psm2's hand is the buffer.
    scenario = parse_scenario(
        "pegs: {green: null, yellow: null, grey1: null, grey2: null, grey3: null, grey4: null,"
        " red: [-0.06, 0.03], blue: [-0.06, -0.03]}\nrings:\n  red: {peg: blue}\n  blue: {peg: red}\n"
    )
    facts = facts_from_scenario(scenario)
    result = planner.plan(facts)
    assert result.status == "plan" and any(a.kind == "move_center" for a in result.actions)
    assert result.horizon == bfs_horizon(facts, parallel=False)


def test_timeout_is_reported_not_hung() -> None:
    facts = facts_from_scenario(load_scenario("complete"))
    result = TaskPlanner().plan(facts, "parallel", timeout=0.005)
    assert result.status == "timeout" and not result.optimal
    assert any(line.startswith("timeout") for line in result.explanation)


@pytest.mark.parametrize(
    "atoms,needle",
    [
        (
            ["in_hand(psm1,ring,red)", "in_hand(psm2,ring,red)", "closed_gripper(psm1)", "closed_gripper(psm2)"],
            "two hands",
        ),
        (["on(ring,red,peg,grey1)", "on(ring,red,peg,blue)"], "two pegs"),
        (["on(ring,red,peg,grey1)", "on(ring,blue,peg,grey1)"], "holds two rings"),
        (["reachable(psm1,ring,purple)"], "unknown ring colour"),
        (["reachable(psm3,peg,red)"], "unknown arm"),
        (["in_hand(psm1,ring,red)"], r"needs closed_gripper\(psm1\)"),
        (["distance(psm1,ring,red,3)", "distance(psm1,ring,red,4)"], "twice"),
    ],
)
def test_inconsistent_facts_are_refused_before_solving(planner: TaskPlanner, atoms: list[str], needle: str) -> None:
    with pytest.raises(InconsistentFactsError, match=needle):
        planner.plan(SensedFacts.from_atoms(atoms))


@pytest.mark.parametrize("name", ["a", "a-transfer"])
def test_two_ring_paper_scenarios_in_parallel_match_search(planner: TaskPlanner, name: str) -> None:
    # a: the arm that hands the yellow ring over may not leave while psm2 grasps it
    facts = facts_from_scenario(load_scenario(name))
    result = planner.plan(facts, "parallel")
    assert check_plan(facts, _json_actions(result), result.horizon, True) == []
    assert result.horizon == bfs_horizon(facts, parallel=True)


def test_switching_to_parallel_adds_the_parallel_checkpoints() -> None:
    # sequential mode checks the bound at every third step; a parallel call on the same program
    # adds its checkpoints (every second step, with the per-ring steps and the hand-over chain)
    # and plans as a fresh planner does
    facts = facts_from_scenario(load_scenario("complete"))
    planner = TaskPlanner()
    sequential = planner.plan(facts)
    assert ("bound_state", 2) not in planner._parts and ("bound_state", 3) in planner._parts
    assert not any(name == "bound_parallel" for name, _ in planner._parts)
    parallel = planner.plan(facts, mode="parallel")
    assert all({("bound_state", t), ("bound_parallel", t)} <= planner._parts for t in range(0, parallel.horizon + 1, 2))
    assert parallel.horizon == TaskPlanner().plan(facts, mode="parallel").horizon
    assert check_plan(facts, _json_actions(parallel), parallel.horizon, True) == []
    assert planner.plan(facts).horizon == sequential.horizon == 28


# ---------------------------------------------------------------- issue 11 regressions
# psm1 holds red on grey1; both arms reach grey1; only psm2 reaches peg red; psm1 alone reaches
# blue and peg blue. psm1 lets go of red in place at step 1 while psm2 approaches it, then each
# arm takes its ring home: 5 steps in parallel (the planner said 8, "optimal"), 10 in sequence.
HELD_ON_A_SHARED_PEG = SensedFacts.from_atoms(
    [
        "in_hand(psm1,ring,red)",
        "closed_gripper(psm1)",
        "on(ring,red,peg,grey1)",
        "reachable(psm1,peg,grey1)",
        "reachable(psm2,peg,grey1)",
        "reachable(psm2,peg,red)",
        "reachable(psm1,ring,blue)",
        "reachable(psm1,peg,blue)",
    ]
)


@pytest.mark.parametrize("mode,shortest", [("parallel", 5), ("sequential", 10)])
def test_a_ring_held_on_a_peg_the_other_arm_reaches_plans_at_its_shortest(mode: str, shortest: int) -> None:
    facts = HELD_ON_A_SHARED_PEG
    assert bfs_horizon(facts, mode == "parallel") == shortest
    result = TaskPlanner().plan(facts, mode)
    assert result.status == "plan" and result.optimal and result.horizon == shortest
    assert result.lower_bound <= shortest
    assert check_plan(facts, _json_actions(result), result.horizon, mode == "parallel") == []


@pytest.mark.parametrize("mode", ["sequential", "parallel"])
@pytest.mark.parametrize("peg_reached", [True, False])
def test_a_ring_held_on_its_own_peg_needs_only_its_release(mode: str, peg_reached: bool) -> None:
    # the goal counts a ring home once it is on its peg and released (the planner said 3 steps)
    facts = SensedFacts.from_atoms(
        ["in_hand(psm1,ring,red)", "closed_gripper(psm1)", "on(ring,red,peg,red)"]
        + (["reachable(psm1,peg,red)"] if peg_reached else [])
    )
    result = TaskPlanner().plan(facts, mode)
    assert [a.atom for a in result.actions] == ["release(psm1)"] and result.horizon == 1 == bfs_horizon(
        facts, mode == "parallel"
    )
    assert result.optimal and result.lower_bound == 1


def test_a_ring_on_its_own_peg_in_no_hand_needs_nothing(planner: TaskPlanner) -> None:
    facts = SensedFacts.from_atoms(
        [
            "reachable(psm1,ring,red)",
            "on(ring,red,peg,red)",
            "in_hand(psm2,ring,blue)",
            "closed_gripper(psm2)",
            "on(ring,blue,peg,blue)",
        ]
    )
    result = planner.plan(facts)
    assert [a.atom for a in result.actions] == ["release(psm2)"] and result.lower_bound == 1


def test_no_plan_when_the_rings_block_each_other_is_proven_by_exhaustive_search() -> None:
    # psm1 holds green, psm2 holds yellow, blue sits on the green peg: no free peg to park a
    # ring, so no hand-over can ever start; the ASP horizons alone would never prove it
    facts = SensedFacts.from_atoms(
        [
            "reachable(psm1,ring,green)",
            "reachable(psm1,ring,yellow)",
            "reachable(psm2,ring,blue)",
            "reachable(psm2,ring,green)",
            "reachable(psm2,ring,yellow)",
            "reachable(psm1,peg,blue)",
            "reachable(psm2,peg,green)",
            "reachable(psm2,peg,yellow)",
            "on(ring,blue,peg,green)",
            "on(ring,yellow,peg,grey2)",
            "in_hand(psm1,ring,green)",
            "in_hand(psm2,ring,yellow)",
            "closed_gripper(psm1)",
            "closed_gripper(psm2)",
        ]
    )
    for mode in ("sequential", "parallel"):
        assert bfs_horizon(facts, mode == "parallel") is None
        result = TaskPlanner(timeout=10).plan(facts, mode)
        assert result.status == "unsatisfiable" and not result.optimal and result.core
        assert any("search of every state" in line for line in result.explanation)


def test_a_receiver_is_left_at_no_place_when_the_ring_is_carried_off() -> None:
    # seen in `complete` (sequential, before the rule): after move(psm2,center) psm2 went on to
    # ring red holding blue, and psm1 then grasped blue at the centre, where blue no longer was
    from autosurg.reasoning.model import Problem, apply

    facts = SensedFacts.from_atoms(
        ["in_hand(psm2,ring,blue)", "closed_gripper(psm2)", "reachable(psm2,ring,red)", "reachable(psm1,peg,blue)"]
    )
    model = Problem.from_facts(facts)
    s = apply(model.initial, (("move_center", "psm2", None),))
    assert s.loc[0] == ("ring", "blue") and not list(model.action_errors(s, ("grasp", "psm1", "blue")))
    for move in (("move_ring", "psm2", "red"), ("move_peg", "psm2", "blue")):
        t = apply(s, (move,))
        assert t.loc[0] is None
        assert list(model.action_errors(t, ("grasp", "psm1", "blue")))
    # the same move by psm1 itself (both arms moving) puts psm1 where it went
    t = apply(s, (("move_ring", "psm2", "red"), ("move_peg", "psm1", "blue")))
    assert t.loc[0] == ("peg", "blue")


def test_b_is_planned_by_clingo_alone_five_horizons_above_its_bound(monkeypatch: pytest.MonkeyPatch) -> None:
    # b's bound is 10 (two rings, 5 actions each) and its shortest plan 15 (one ring parked on
    # a grey peg first): clingo refutes 10..14 itself. The reference model's search, there to
    # prove that no plan exists, would cost most of the plan's time here (a plateau of hundreds
    # of states), so it must not run while a plan lies within six horizons of the bound.
    import autosurg.reasoning.planner as planner_module

    def no_search(*args: object) -> int | None:
        raise AssertionError("the reference model was searched")

    monkeypatch.setattr(planner_module, "witness_length", no_search)
    facts = facts_from_scenario(load_scenario("b"))
    for mode in ("sequential", "parallel"):
        result = TaskPlanner(timeout=30).plan(facts, mode)
        assert result.status == "plan" and result.optimal and result.lower_bound == 10 and result.horizon == 15
        assert check_plan(facts, _json_actions(result), result.horizon, mode == "parallel") == []

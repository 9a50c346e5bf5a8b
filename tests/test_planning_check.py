"""``autosurg check planner``: the planner agrees with an independent search on random facts, and
the checker does flag a planner that is wrong."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from typer.testing import CliRunner

import autosurg.reasoning.program as program_module
from autosurg.cli import app
from autosurg.reasoning import PlanResult, TaskPlanner
from autosurg.reasoning.differential import check_case, run
from autosurg.world import SensedFacts

# psm1 holds red on grey1, both arms reach grey1, only psm2 reaches peg red, psm1 alone reaches
# blue and peg blue (issue 11)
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


def test_the_planner_agrees_with_search_on_random_cases() -> None:
    # 150 cases, each planned in both modes (300 planner calls; about 30 s)
    report = run(150, seed=20260115)
    assert report.disagreements == [], [d.pasteable() + " " + d.detail for d in report.disagreements[:3]]
    assert report.checked >= 290 and report.skipped <= 10
    # every pattern of the generator occurs (patterns_of names them)
    wanted = {
        "ring on base",
        "ring on own peg",
        "ring on grey peg",
        "ring on colour peg",
        "held, on base",
        "held, on own peg",
        "held, on grey peg",
        "held, on colour peg",
        "closed gripper, nothing held",
        "hidden ring",
        "ring reached by no arm",
        "ring reached by one arm",
        "ring reached by both arms",
        "peg reached by no arm",
        "peg reached by one arm",
        "peg reached by both arms",
        "ring on a peg reached otherwise than its peg",
        "ring outside the goal",
        "sequential",
        "parallel",
        "optimize",
        "no optimize",
    }
    assert wanted <= set(report.patterns), wanted - set(report.patterns)
    assert report.outcomes["unsatisfiable"] > 0 and report.outcomes["plan, fewest inversions searched"] > 0


def _wrong(result: PlanResult, **change: Any) -> PlanResult:
    return dataclasses.replace(result, **change)


@pytest.mark.parametrize(
    "lie,kind",
    [
        (lambda r: _wrong(r, horizon=r.horizon + 1), "horizon"),
        (lambda r: _wrong(r, optimal=False), "optimal"),
        (lambda r: _wrong(r, lower_bound=r.horizon + 1), "lower_bound"),
        (lambda r: _wrong(r, actions=r.actions[1:]), "plan"),
        (lambda r: _wrong(r, status="unsatisfiable"), "status"),
        (lambda r: _wrong(r, status="timeout"), "timeout"),
        (
            lambda r: _wrong(
                r, actions=[dataclasses.replace(a, enabled_by=("in_hand(psm2,ring,green)",)) for a in r.actions]
            ),
            "explanation",
        ),
    ],
)
def test_the_checker_flags_a_stubbed_wrong_result(lie: Callable[[PlanResult], PlanResult], kind: str) -> None:
    planner = TaskPlanner()
    outcome, found = check_case(lambda *a: lie(planner.plan(*a)), HELD_ON_A_SHARED_PEG, "parallel", False, 10)
    assert kind in {d.kind for d in found}
    pasted = found[0].pasteable()
    assert pasted.startswith("SensedFacts.from_atoms([") and eval(pasted.split(", mode=")[0]) == HELD_ON_A_SHARED_PEG


@pytest.fixture
def unsafe_rule(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The planner with the pruning rule issue 11 found unsafe added back: no approach to a
    ring the other arm holds."""
    text = program_module.encoding_text.__wrapped__

    def with_rule(names: tuple[str, ...] = program_module.ENCODING) -> str:
        extra = "\n#program step(t).\n:- move_ring(A,C,t), held(C,t-1).\n" if "pruning.lp" in names else ""
        return text(names) + extra

    def clear() -> None:
        for cache in (program_module.encoding_statements, program_module.preconditions_for):
            cache.cache_clear()
        program_module._DECLARED.clear()

    clear()
    monkeypatch.setattr(program_module, "encoding_text", with_rule)
    yield
    monkeypatch.undo()
    clear()


def test_the_checker_flags_the_unsafe_pruning_rule(unsafe_rule: None) -> None:
    # psm1 can let go of red on grey1 at step 1 while psm2 approaches it: 5 steps; the rule
    # makes psm2 wait a step, and the planner would claim 6 is the shortest
    outcome, found = check_case(TaskPlanner().plan, HELD_ON_A_SHARED_PEG, "parallel", False, 10)
    assert [d.kind for d in found] == ["horizon"] and "horizon is 6, the shortest is 5" in found[0].detail


runner = CliRunner()


def test_check_planner_command(monkeypatch: pytest.MonkeyPatch) -> None:
    res = runner.invoke(app, ["check", "planner", "--cases", "4", "--seed", "3", "--json"])
    assert res.exit_code == 0, res.stdout
    doc = json.loads(res.stdout)
    assert (
        doc["cases"] == 4 and doc["seed"] == 3 and doc["disagreements"] == [] and doc["checked"] + doc["skipped"] == 8
    )
    # a planner that claims one step more than the shortest: every case is printed, exit 1
    real = TaskPlanner.plan

    def one_step_more(self: TaskPlanner, *args: Any, **kwargs: Any) -> PlanResult:
        result = real(self, *args, **kwargs)
        return _wrong(result, horizon=result.horizon + 1) if result.status == "plan" else result

    monkeypatch.setattr(TaskPlanner, "plan", one_step_more)
    res = runner.invoke(app, ["check", "planner", "--cases", "3", "--seed", "3", "--mode", "sequential"])
    assert res.exit_code == 1 and "SensedFacts.from_atoms([" in res.stdout and "horizon" in res.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--cases", "0"],
        ["--mode", "all"],
        ["--rings", "5"],
        ["--optimize", "maybe"],
        ["--timeout", "0"],
        ["--max-states", "0"],
    ],
)
def test_check_planner_refuses_bad_arguments(args: list[str]) -> None:
    res = runner.invoke(app, ["check", "planner", *args])
    assert res.exit_code == 2 and "Traceback" not in res.output

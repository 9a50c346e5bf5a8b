"""``autosurg bench planning`` and its references compare the same work.

Checked here: clingo's incremental mode (the ``incmode`` reference) finds our shortest horizon
and optimum, honours its time budget and leaves the process usable; Fast Downward's phases
come from its own log and nest (search within the planner's time within the whole call); the
JSON rows carry each reference only where it solves the same problem (no Fast Downward ratio
on parallel or optimising rows) and their ratios are computed from the medians shown.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from clingo import ast
from typer.testing import CliRunner

from autosurg.awareness import facts_from_scenario
from autosurg.bench.fast_downward import FastDownward, log_phases
from autosurg.bench.incmode import IncmodeReference, incmode_program
from autosurg.cli import app
from autosurg.reasoning import TaskPlanner
from autosurg.reasoning.planner import encoding_text
from autosurg.world import load_scenario

runner = CliRunner()


def test_incmode_finds_our_horizon_and_optimum() -> None:
    ref = IncmodeReference()
    try:
        for name, mode, optimize in (
            ("a", "sequential", False),
            ("a", "sequential", True),
            ("a", "parallel", True),
            ("c", "parallel", False),
        ):
            facts = facts_from_scenario(load_scenario(name))
            ours = TaskPlanner().plan(facts, mode, optimize)
            run = ref.solve(facts, mode, optimize, timeout=60)
            assert run.horizon == ours.horizon, (name, mode, optimize)
            if optimize:
                assert run.cost == ours.cost, (name, mode)
            assert 0 < ref.parse_s(facts, mode, optimize) < run.elapsed_s
    finally:
        ref.close()


def _statements(text: str) -> list[tuple[str, str]]:
    """(part name, statement) for every rule and directive of a program, comments left out."""
    part, out = "base", []

    def visit(stmt: ast.AST) -> None:
        nonlocal part
        if stmt.ast_type == ast.ASTType.Program:
            part = stmt.name
        elif stmt.ast_type != ast.ASTType.Comment:
            out.append((part, str(stmt)))

    ast.parse_string(text, visit)
    return out


def test_incmode_program_is_the_domain_with_incmode_part_names() -> None:
    # Every statement of the domain is kept, in its part, except that state(t) is now check(t)
    # and optimize_step(t) is step(t); the wrapper adds incmode's include and shows query/1.
    for optimize, names in ((False, ("domain.lp",)), (True, ("domain.lp", "optimize.lp"))):
        renamed = {"state": "check", "optimize_step": "step"}
        domain = [(renamed.get(part, part), stmt) for part, stmt in _statements(encoding_text(names))]
        program = _statements(incmode_program(optimize))
        assert program[-len(domain) :] == domain
        assert not {part for part, _ in program} & {"state", "optimize_step"}
    assert "#include <incmode>." in incmode_program(False)


def test_incmode_honours_its_budget_and_later_runs_still_work(capfd: pytest.CaptureFixture[str]) -> None:
    ref = IncmodeReference()
    try:
        complete = facts_from_scenario(load_scenario("complete"))
        stopped = ref.solve(complete, "sequential", False, timeout=1)
        assert stopped.horizon is None and stopped.cost is None and stopped.elapsed_s < 10
        # after clingo's time limit fired once, the next run is unaffected and prints nothing
        again = ref.solve(facts_from_scenario(load_scenario("a")), "sequential", False, timeout=60)
        assert again.horizon == 12
    finally:
        ref.close()
    said = capfd.readouterr()
    assert said.out == "" and said.err == ""


def test_fast_downward_phases_come_from_its_log_and_nest() -> None:
    fd = FastDownward()
    run = fd.solve(fd.problem(facts_from_scenario(load_scenario("a"))), timeout=60)
    assert run.plan_length == 12
    assert run.search_s is not None and run.planner_s is not None and run.translate_s is not None, run
    assert 0 < run.search_s < run.planner_s < run.total_s
    assert 0 < run.translate_s < run.planner_s
    assert log_phases("no phases here") == {"planner_s": None, "translate_s": None, "search_s": None}


def test_bench_planning_json_rows_compare_the_same_problem(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Three small rows of Table I (the full table takes minutes) and the re-plan rows.
    import autosurg.bench.planning as planning

    monkeypatch.setattr(
        planning, "ROWS", [("a", "sequential", False), ("a", "sequential", True), ("c", "parallel", False)]
    )
    out = tmp_path / "planning.json"
    res = runner.invoke(app, ["bench", "planning", "--repeat", "2", "--json", str(out)])
    assert res.exit_code == 0, res.stdout
    rows = {r["name"]: r for r in json.loads(out.read_text())["rows"]}
    assert set(rows) == {
        "a/sequential",
        "a/sequential/optimize",
        "c/parallel",
        "replan/a",
        "replan/b",
        "replan/c",
        "replan/complete",
    }
    for name in ("a/sequential", "a/sequential/optimize", "c/parallel"):
        row = rows[name]
        assert row["horizon"] == row["baseline_horizon"] == row["incmode_horizon"] and row["runs"] == 2
        assert row["speedup_vs_baseline"] == row["baseline_median_s"] / row["median_s"]
        assert row["speedup_vs_incmode"] == row["incmode_median_s"] / row["median_s"]
    seq = rows["a/sequential"]
    assert seq["fast_downward_plan_length"] == seq["horizon"]
    assert seq["fast_downward_search_s"] < seq["fast_downward_total_s"]
    assert seq["speedup_vs_fast_downward_search"] == seq["fast_downward_search_s"] / seq["median_s"]
    assert seq["speedup_vs_fast_downward_total"] == seq["fast_downward_total_s"] / seq["median_s"]
    for name in ("a/sequential/optimize", "c/parallel"):
        assert not any(
            key.startswith(("fast_downward_", "speedup_vs_fast_downward"))
            for key in rows[name]
            if key != "fast_downward_note"
        ), name
        assert rows[name]["fast_downward_note"].startswith("not compared")
    assert rows["a/sequential/optimize"]["incmode_cost"] == rows["a/sequential/optimize"]["cost"]
    # the paper's scenario C ran in parallel mode
    assert rows["c/parallel"]["paper_s"] == 0.113 and rows["a/sequential"]["paper_s"] == 0.108
    assert rows["replan/complete"]["horizon"] == 25

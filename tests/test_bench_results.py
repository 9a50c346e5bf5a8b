"""The committed benchmark results (benchmarks/results/*.json) and the README's report of them.

Each file follows the JSON contract of DESIGN.md; the like-with-like rules hold in the data
the README quotes (a reference's ratio only where it solved the same problem, ratios computed
from the medians shown, references agreeing on the horizon); and every row of every file is
in the README's Benchmarks section, met or not. No timing thresholds: the figures are the
host's.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = sorted((ROOT / "benchmarks" / "results").glob("*.json"))


def _doc(name: str) -> dict:
    return json.loads((ROOT / "benchmarks" / "results" / f"{name}.json").read_text())


@pytest.mark.parametrize("path", RESULTS, ids=[p.stem for p in RESULTS])
def test_result_files_follow_the_contract(path: Path) -> None:
    doc = json.loads(path.read_text())
    assert doc["benchmark"] == path.stem and set(doc["machine"]) == {"cpu", "cores", "python"}
    names = [row["name"] for row in doc["rows"]]
    assert names and len(names) == len(set(names))
    for row in doc["rows"]:
        assert isinstance(row["median_s"], float) and row["median_s"] > 0 and isinstance(row["runs"], int)
        for key in row:
            if key.startswith("speedup_vs_") and row[key] is not None:
                ref = key.removeprefix("speedup_vs_")
                timed = row.get(f"{ref}_median_s", row.get(f"{ref}_s"))
                assert row[key] == pytest.approx(timed / row["median_s"]), (row["name"], key)


def test_planning_rows_compare_the_same_problem() -> None:
    rows = [r for r in _doc("planning")["rows"] if not r["name"].startswith("replan/")]
    assert len(rows) == 12
    for row in rows:
        mode, optimize = row["name"].split("/")[1], row["name"].endswith("/optimize")
        for ref in ("baseline", "incmode"):  # a reference out of its budget found no horizon
            assert row[f"{ref}_horizon"] == row["horizon"] or row[f"{ref}_timed_out"], (row["name"], ref)
        fd_keys = [
            k for k in row if k.startswith(("fast_downward_", "speedup_vs_fast_downward")) and k != "fast_downward_note"
        ]
        if mode == "sequential" and not optimize and row.get("fast_downward_timed_out"):
            # out of its budget: no plan, no phases, the ratio a lower bound on the budget
            assert row["fast_downward_plan_length"] is None and row["fast_downward_search_s"] is None
            assert row["fast_downward_total_s"] >= 60.0
            assert row["speedup_vs_fast_downward_total"] == pytest.approx(
                row["fast_downward_total_s"] / row["median_s"]
            )
        elif mode == "sequential" and not optimize:
            assert row["fast_downward_plan_length"] == row["horizon"]
            assert row["fast_downward_search_s"] < row["fast_downward_planner_s"] < row["fast_downward_total_s"]
            assert row["fast_downward_translate_s"] < row["fast_downward_planner_s"]
        else:  # the PDDL model has no parallel plans and no preference: no figure, no ratio
            assert fd_keys == [] and row["fast_downward_note"].startswith("not compared"), row["name"]
        if optimize:
            assert "incmode_cost" in row and "cost" in row
    paper = {r["name"]: r["paper_s"] for r in rows if "paper_s" in r}
    assert paper == {
        "a/sequential": 0.108,
        "a/sequential/optimize": 0.424,
        "b/sequential": 0.133,
        "c/parallel": 0.113,
        "complete/sequential": 1.780,
        "complete/sequential/optimize": 8.636,
    }


def test_motion_rows_compare_the_same_motion() -> None:
    rows = {r["name"]: r for r in _doc("motion")["rows"]}
    free, avoiding = rows["rollout_1khz_pose"], rows["rollout_1khz_pose_8obstacles"]
    for row in (free, avoiding):
        assert (
            "semi-implicit Euler" in row["integrator"]
            and "semi-implicit Euler" in row["movement_primitives_integrator"]
        )
        assert row["steps"] == row["movement_primitives_steps"] == 1000
    assert free["min_peg_clearance_mm"] < 0 < avoiding["min_peg_clearance_mm"]
    assert free["movement_primitives_path_deviation_mm"] < 1.0


def test_readme_reports_every_row() -> None:
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Benchmarks") :]
    motion_table = readme[readme.index("## Motion") : readme.index("## Running a task end to end")]
    for path in RESULTS:
        for row in json.loads(path.read_text())["rows"]:
            shown = re.search(rf"\|\s*`?{re.escape(row['name'])}`?[\s|(:]", section)
            assert shown, f"{path.stem}: row {row['name']} is missing from the README's Benchmarks section"
    for row in _doc("motion")["rows"]:
        assert row["name"] in motion_table, f"motion row {row['name']} is missing from the Motion section"

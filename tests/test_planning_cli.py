"""``autosurg plan`` and ``autosurg bench`` invoked as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from autosurg.cli import app
from autosurg.world import SensedFacts
from plan_model import check_plan

runner = CliRunner()


def test_plan_json_contract() -> None:
    res = runner.invoke(app, ["plan", "a", "--json"])
    assert res.exit_code == 0
    doc = json.loads(res.stdout)
    assert set(doc) == {
        "scenario",
        "mode",
        "optimize",
        "facts",
        "notes",
        "status",
        "horizon",
        "optimal",
        "actions",
        "lower_bound",
        "cost",
        "core",
        "explanation",
        "times",
    }
    assert (doc["scenario"], doc["mode"], doc["optimize"], doc["notes"]) == ("a", "sequential", True, [])
    assert doc["status"] == "plan" and doc["horizon"] == 12 and doc["optimal"] is True and doc["lower_bound"] == 12
    # scenario a optimises (Fig. 5): some shortest plan approaches every ring closest first
    assert doc["core"] == [] and doc["cost"] == 0
    assert set(doc["times"]) == {"ground_s", "solve_s", "total_s"}
    assert all(set(a) == {"step", "arm", "atom", "enabled_by", "achieves", "ends"} for a in doc["actions"])
    assert {"move(psm1,center)", "release(psm2)", "extract(psm1,ring,red)"} <= {a["atom"] for a in doc["actions"]}
    extract = next(a for a in doc["actions"] if a["atom"] == "extract(psm1,ring,red)")
    assert set(extract["enabled_by"]) == {"in_hand(psm1,ring,red)", "on(ring,red,peg,grey1)"}
    assert extract["ends"] == ["on(ring,red,peg,grey1)"]
    placed = [a for a in doc["actions"] if "on(ring,yellow,peg,yellow)" in a["achieves"]]
    assert [a["atom"] for a in placed] == ["release(psm2)"]


def test_plan_json_actions_replay(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("rings:\n  green: {base: [-0.04, 0.0]}\n  blue: {base: [0.04, 0.0]}\nplanning: {mode: parallel}\n")
    res = runner.invoke(app, ["plan", str(path), "--json"])
    doc = json.loads(res.stdout)
    facts = SensedFacts.from_atoms(
        [
            "reachable(psm1,ring,green)",
            "reachable(psm2,ring,blue)",
            *[f"reachable(psm1,peg,{p})" for p in ("red", "blue", "grey1", "grey2")],
            *[f"reachable(psm2,peg,{p})" for p in ("green", "yellow", "grey3", "grey4")],
        ]
    )
    assert check_plan(facts, doc["actions"], doc["horizon"], parallel=True) == []


def test_plan_human_output_explains() -> None:
    res = runner.invoke(app, ["plan", "b", "--optimize"])
    assert res.exit_code == 0
    assert "Explanation" in res.stdout and "grey" in res.stdout and "Optimisation" in res.stdout


def test_a_ring_whose_own_peg_is_removed_is_refused_before_planning(tmp_path: Path) -> None:
    # every peg but red and blue removed: the green ring could never go home
    path = tmp_path / "stuck.yaml"
    path.write_text(
        "pegs: {green: null, yellow: null, grey1: null, grey2: null, grey3: null, grey4: null}\n"
        "rings:\n  green: {base: [-0.04, 0.0]}\n"
    )
    res = runner.invoke(app, ["plan", str(path), "--json"])
    assert res.exit_code == 2, res.output
    assert "field 'rings.green' is a ring whose own peg green is not on the board" in res.output
    assert "Traceback" not in res.output


def test_unsatisfiable_json_carries_the_conflict_core(tmp_path: Path) -> None:
    # each arm holds the ring only the other can place, and the two rings' pegs are the only
    # ones: parked on the other's peg, each blocks the other's way home
    path = tmp_path / "swap.yaml"
    path.write_text(
        "pegs: {green: null, yellow: null, grey1: null, grey2: null, grey3: null, grey4: null,"
        " red: [0.06, 0.03], blue: [-0.06, -0.03]}\nrings:\n  red: {hand: psm1}\n  blue: {hand: psm2}\n"
    )
    res = runner.invoke(app, ["plan", str(path), "--json"])
    doc = json.loads(res.stdout)
    assert res.exit_code == 1 and doc["status"] == "unsatisfiable" and doc["optimal"] is False, doc
    assert (
        doc["core"][0]
        == "Placing ring red on its peg is impossible because a ring cannot be placed on an occupied peg."
    )
    assert all(line in doc["explanation"] for line in doc["core"])


def test_timeout_exits_1() -> None:
    res = runner.invoke(app, ["plan", "complete", "--mode", "parallel", "--timeout", "0.01", "--json"])
    assert res.exit_code == 1 and json.loads(res.stdout)["status"] == "timeout"


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "autosurg.cli", *args], capture_output=True, text=True, timeout=120)


def test_bad_input_exits_2_with_one_sentence(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("rings:\n  red: {peg: nowhere}\n")
    for args in (
        ["plan", str(bad)],
        ["plan", "no-such-scenario"],
        ["plan", "a", "--mode", "both"],
        ["plan", "a", "--timeout", "-1"],
        ["bench", "nope"],
    ):
        res = _run(*args)
        assert res.returncode == 2, args
        assert "Traceback" not in res.stderr and res.stderr.strip().count("\n") == 0, res.stderr
    assert "rings.red.peg" in _run("plan", str(bad)).stderr


def test_plan_json_carries_scenario_mode_facts_and_hidden_rings(tmp_path: Path) -> None:
    path = tmp_path / "h.yaml"
    path.write_text("rings:\n  red: {base: [-0.04, 0.0]}\n  green: hidden\n")
    res = runner.invoke(app, ["plan", str(path), "--json", "--mode", "parallel"])
    doc = json.loads(res.stdout)
    assert res.exit_code == 0 and doc["scenario"] == "h" and doc["mode"] == "parallel" and doc["optimize"] is False
    assert "reachable(psm1,ring,red)" in doc["facts"] and not any("ring,green" in f for f in doc["facts"])
    assert doc["notes"] == ["ring green is hidden: it is not part of the plan until it is seen"]


def test_plan_table_gives_every_action_an_effect() -> None:
    res = runner.invoke(app, ["plan", "b"], env={"COLUMNS": "200"})
    rows = [line for line in res.stdout.splitlines() if "release(psm" in line or "extract(psm" in line]
    assert rows and all("no longer" in line for line in rows)

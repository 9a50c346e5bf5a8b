"""``autosurg perceive`` invoked as a command."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from autosurg.cli import app

runner = CliRunner()


def test_perceive_json_reports_rings_and_pegs_with_errors():
    result = runner.invoke(app, ["perceive", "a", "--json", "--seed", "4", "--realism", "ideal"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["status"] == "ok" and doc["seed"] == 4 and doc["scenario"] == "a"
    assert doc["realism"] == "ideal" and doc["calibration"] is None  # the true camera pose
    assert doc["rings"]["red"]["status"] == "retrieved" and doc["rings"]["red"]["centre_error_mm"] < 1.0
    assert doc["rings"]["yellow"]["normal_error_deg"] < 3.0
    assert doc["rings"]["blue"]["status"] == "not retrieved" and doc["rings"]["blue"]["correct"]
    assert len(doc["pegs"]) == 8 and all(p["position_error_mm"] < 1.0 for p in doc["pegs"].values())


def test_perceive_defaults_to_the_dvrk_error_model_with_a_calibrated_camera():
    result = runner.invoke(app, ["perceive", "a", "--json", "--seed", "4"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    cal = doc["calibration"]
    assert doc["realism"] == "dvrk" and cal["poses"] >= 10
    # the hand-eye estimate is far better than the nominal pose, and never the truth
    assert 0.0 < cal["board_point_error_mm"] < 0.5 * cal["nominal_board_point_error_mm"]
    # what perception then reports is off by the calibration (PSM1's believed frame): a few mm
    assert doc["rings"]["red"]["status"] == "retrieved" and doc["rings"]["red"]["centre_error_mm"] < 4.0


def test_perceive_analytic_renderer_table():
    result = runner.invoke(app, ["perceive", "complete", "--renderer", "analytic"])
    assert result.exit_code == 0, result.output
    assert "analytic ray-cast" in result.stdout and result.stdout.count("found") >= 4


def test_perceive_calls_a_ring_the_scene_lacks_absent_not_missed():
    result = runner.invoke(app, ["perceive", "a", "--renderer", "analytic"], env={"COLUMNS": "120"})
    assert result.exit_code == 0, result.output
    rings_table = result.stdout.split("pegs")[0]  # the ring table comes first
    rows = {
        line.split()[1]: line
        for line in rings_table.splitlines()
        if line.startswith("│") and line.split()[1] in ("red", "yellow", "blue", "green")
    }
    assert "found" in rows["red"] and "found" in rows["yellow"]
    assert "absent (correct)" in rows["blue"] and "absent (correct)" in rows["green"]
    assert "not retrieved" not in result.stdout and "MISSED" not in result.stdout


def test_perceive_bad_input_is_one_sentence_and_exit_2():
    result = runner.invoke(app, ["perceive", "no-such-scenario"])
    assert result.exit_code == 2 and "Traceback" not in result.output
    result = runner.invoke(app, ["perceive", "a", "--renderer", "magic"])
    assert result.exit_code == 2 and "--renderer" in result.output
    result = runner.invoke(app, ["perceive", "a", "--realism", "perfect"])
    assert result.exit_code == 2 and "perfect" in result.output and "Traceback" not in result.output
    result = runner.invoke(app, ["perceive", "a", "--renderer", "analytic", "--realism", "dvrk"])
    assert result.exit_code == 2 and "--realism" in result.output

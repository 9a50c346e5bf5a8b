"""``autosurg sim`` invoked as a user would."""

import json

from typer.testing import CliRunner

from autosurg.cli import app

runner = CliRunner()


def test_sim_steps_reports_rest():
    res = runner.invoke(app, ["sim", "b", "--steps", "200", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["at_rest"] is True and doc["rings"]["green"]["peg"] == "green"


def test_sim_snapshot(tmp_path):
    import cv2

    out = tmp_path / "view.png"
    res = runner.invoke(app, ["sim", "a", "--snapshot", str(out)])
    assert res.exit_code == 0, res.output
    img = cv2.imread(str(out))
    assert img.shape == (480, 1280, 3)


def test_sim_bad_input():
    assert runner.invoke(app, ["sim", "nope", "--steps", "3"]).exit_code == 2
    assert runner.invoke(app, ["sim", "a"]).exit_code == 2
    assert runner.invoke(app, ["sim", "a", "--snapshot", "x.jpg"]).exit_code == 2

"""``autosurg sim`` invoked as a user would."""

import json

import numpy as np
from typer.testing import CliRunner

from autosurg.cli import app

runner = CliRunner()


def test_sim_steps_reports_rest():
    res = runner.invoke(app, ["sim", "b", "--steps", "200", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["at_rest"] is True and doc["rings"]["green"]["peg"] == "green"
    assert doc["realism"]["profile"] == "dvrk" and "drawn" in doc["realism"]  # the default error model, described


def test_sim_realism_choice_and_bad_profile(tmp_path):
    res = runner.invoke(app, ["sim", "b", "--steps", "10", "--json", "--realism", "ideal"])
    assert res.exit_code == 0 and json.loads(res.stdout)["realism"]["profile"] == "ideal"
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera:\n  rms_factor: -1\n")
    res = runner.invoke(app, ["sim", "b", "--steps", "10", "--realism", str(bad)])
    assert res.exit_code == 2 and "camera.rms_factor" in res.output and "Traceback" not in res.output


def test_sim_snapshot(tmp_path):
    import cv2

    out = tmp_path / "view.png"
    res = runner.invoke(app, ["sim", "a", "--snapshot", str(out)])
    assert res.exit_code == 0, res.output
    img = cv2.imread(str(out))
    from autosurg.cli.sim import SCALE_WIDTH

    assert img.shape == (480, 1280 + SCALE_WIDTH, 3)
    # the colour scale runs from the colour map's near end (top) to its far end (bottom)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    rgb = img[..., ::-1].astype(int)
    near, far = rgb[30, 1280 + 14], rgb[460, 1280 + 14]
    assert np.abs(near - np.array(cmap(0.0)[:3]) * 255).max() < 12
    assert np.abs(far - np.array(cmap(1.0)[:3]) * 255).max() < 12


def test_sim_bad_input():
    assert runner.invoke(app, ["sim", "nope", "--steps", "3"]).exit_code == 2
    assert runner.invoke(app, ["sim", "a"]).exit_code == 2
    assert runner.invoke(app, ["sim", "a", "--snapshot", "x.jpg"]).exit_code == 2

"""The README's examples run as written and give what the README says they give.

Covered here: the scenario file example (it loads and can be planned), the task planner
snippet (its commented results are parsed from the README, not repeated here), the realism
profile example, and the hand-eye and simulator snippets (each runs a calibration in MuJoCo,
about 10 s of CPU; their results are checked against the simulator's ground truth), and every
``autosurg`` command line of the README's code blocks, parsed by the CLI itself (every option
and argument it shows is one the command accepts; synopsis lines with placeholders are left
out). Left to other tests: what those commands do (whole episodes, minutes), run by the
paper-set and CLI tests; the DMP snippet, which is a pattern with placeholders
(``other_pegs``, ``start_pose``), not a program.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.world import parse_scenario

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def _block(after_heading: str, lang: str) -> str:
    """The first ``lang`` code block after the heading line ``after_heading``."""
    start = README.index(after_heading)
    match = re.compile(rf"```{lang}\n(.*?)```", re.S).search(README, start)
    assert match, f"no {lang} block after {after_heading!r}"
    return match.group(1)


def test_the_scenario_example_loads_and_is_planned():
    scenario = parse_scenario(_block("## Scenario files", "yaml"), source="README")
    assert scenario.pegs["red"] == (-0.07, 0.04) and "grey4" not in scenario.pegs
    assert {"blue", "green", "yellow", "grey1", "grey2", "grey3"} <= set(scenario.pegs)
    result = TaskPlanner(timeout=20).plan(facts_from_scenario(scenario), mode=scenario.mode)
    assert result.status == "plan" and result.actions


def test_the_planner_snippet_gives_the_results_its_comments_state():
    code = _block("## Task planner", "python")
    claimed = {}
    for line in code.splitlines():
        stmt, _, comment = line.partition("#")
        if stmt.strip().startswith("result.") and comment.strip():
            names = [n.strip() for n in stmt.split(",")]
            values = comment.split(":")[0].strip()
            claimed.update(zip(names, ast.literal_eval(f"({values},)"), strict=True))
    assert set(claimed) == {"result.status", "result.horizon", "result.optimal", "result.lower_bound"}
    scope: dict = {}
    exec(compile(code.replace("print(", "(lambda *a: None)("), "README", "exec"), scope)
    for expr, value in claimed.items():
        assert eval(expr, scope) == value, expr


def test_the_realism_profile_example_loads_over_its_base(tmp_path):
    from autosurg.sim.realism import load_realism

    path = tmp_path / "our-lab.yaml"
    path.write_text(_block("A YAML profile has the same fields", "yaml"))
    profile, base = load_realism(path), load_realism("dvrk")
    assert profile.name == "our-lab"
    assert profile.kinematics.tip_error_mm == (0.5, 2.0) and profile.kinematics.backlash_outer_deg == 0.05
    assert profile.camera.rms_factor == 2.5 and profile.camera.disparity_shift_px == 40
    assert profile.calibration == base.calibration and profile.contact == base.contact  # the rest from dvrk


def test_the_hand_eye_snippet_calibrates_within_a_millimetre():
    scope: dict = {}
    exec(compile(_block("result is scored against the simulator's camera", "python"), "README", "exec"), scope)
    res = scope["res"]
    # the README's target for this run (camera position <= 1 mm), scored against the simulator's camera
    assert res.result.poses == 12 and res.translation_error_mm <= 1.0 and res.rotation_error_deg <= 0.5


def test_the_simulator_snippet_runs_and_hands_over_the_estimated_camera():
    scope: dict = {}
    exec(compile(_block("## Simulator", "python"), "README", "exec"), scope)
    world, cam, cal, frame = scope["world"], scope["cam"], scope["cal"], scope["frame"]
    # cam.T_world_camera is now the hand-eye estimate, whose error against the simulator's own
    # camera is the one the calibration reports (recomputed here from the ground truth)
    assert np.array_equal(cam.T_world_camera, cal.result.T_world_camera)
    truth = world.camera_transform()
    assert abs(np.linalg.norm(cam.T_world_camera[:3, 3] - truth[:3, 3]) * 1e3 - cal.translation_error_mm) < 1e-6
    assert cal.translation_error_mm < 5.0
    points, colours = scope["points"], scope["colours"]
    assert frame is not None and points.ndim == 2 and points.shape[1] == 3 and colours.shape == points.shape
    assert colours.min() >= 0.0 and colours.max() <= 1.0
    assert world.realism_report()["profile"] == "dvrk"


def _readme_command_lines() -> list[str]:
    """Every ``autosurg ...`` line of the README's code blocks (fenced or indented), with its
    backslash continuations joined and its comment and trailing ``&`` dropped."""
    lines, in_fence, out = README.splitlines(), False, []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            in_fence = not in_fence
        elif in_fence or line.startswith("    "):
            text = line.strip()
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1] + " " + lines[i].strip()
            if text.startswith("autosurg "):
                out.append(text.split("  #")[0].split(" # ")[0].strip().removesuffix("&").strip())
        i += 1
    return out


#: Synopsis lines (placeholders in capitals, optional parts in brackets) are usage, not commands.
_SYNOPSIS = re.compile(r"\[|\b(SPEC|DIR|N|D|K|ADDRESS|FILE|SCENARIO)\b")


def test_every_command_line_the_readme_shows_is_accepted_by_the_cli():
    import typer

    from autosurg.cli import app

    commands = [c for c in _readme_command_lines() if not _SYNOPSIS.search(c)]
    assert len(commands) >= 25, commands  # the blocks of Running, Perception, Simulator, Motion, ...
    root = typer.main.get_command(app)
    for line in commands:
        rest = line.split()[1:]
        try:
            ctx = root.make_context("autosurg", list(rest))
            cmd = root
            while hasattr(cmd, "resolve_command"):  # a group: down to the command the line names
                name, cmd, rest = cmd.resolve_command(ctx, rest)
                assert name is not None and cmd is not None, line
                ctx = cmd.make_context(name, list(rest), parent=ctx)  # parses the options: unknown ones raise
        except Exception as exc:  # typer's own click raises a UsageError naming the option
            raise AssertionError(f"README line {line!r}: {exc}") from None
        assert not hasattr(cmd, "resolve_command"), line

"""``autosurg perceive SCENARIO [--json] [--seed N] [--renderer auto|sim|analytic] [--realism PROFILE]``.

Renders a frame of the scenario's initial state, runs the vision pipeline (two frames: the
first estimates the base plane and the pegs, the second is the per-frame pass) and prints
each ring and peg found with its error against the renderer's ground truth. With the
simulator, ``--realism`` (default ``dvrk``) selects the error model; when it hides the
camera's pose, the camera is first calibrated hand-eye in that same world (PSM1 carries the
sphere target through 16 poses) and perception uses the estimate. Exit code 0 when the
frame was processed, 1 when the pipeline refused it.
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from autosurg.world import RING_COLOURS, load_scenario

from ._common import EXIT_FAILED, fail, user_errors

RENDERERS = ("auto", "sim", "analytic")


def register(app: typer.Typer) -> None:
    @app.command("perceive")
    @user_errors
    def perceive(
        scenario: str = typer.Argument(
            ..., metavar="SCENARIO", help="Built-in scenario name or path to a scenario YAML file."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object on stdout and nothing else."),
        seed: int = typer.Option(
            0, "--seed", metavar="N", help="Seed of the camera noise and of the pipeline's RANSAC."
        ),
        renderer: str = typer.Option(
            "auto",
            "--renderer",
            metavar="RENDERER",
            help="sim (MuJoCo camera), analytic (ray-cast renderer) or auto (sim when available).",
        ),
        realism: str | None = typer.Option(
            None,
            "--realism",
            metavar="PROFILE",
            help="Simulator error model: ideal, ideal-contact, dvrk (default), harsh or a YAML file.",
        ),
    ) -> None:
        """Render a frame of SCENARIO, find rings and pegs, compare with ground truth."""
        if renderer not in RENDERERS:
            raise fail(f"--renderer must be one of {', '.join(RENDERERS)}, got {renderer!r}.")
        from autosurg.bench.vision import render, sim_available
        from autosurg.perception import Vision

        if renderer == "sim" and not sim_available():
            raise fail(
                "--renderer sim needs the simulator camera (autosurg.sim.camera), which is not available.", EXIT_FAILED
            )
        use_sim = renderer == "sim" or (renderer == "auto" and sim_available())
        if not use_sim and realism is not None:
            raise fail("--realism applies to the simulator's camera, not to the analytic renderer.")
        profile = None
        if use_sim:
            from autosurg.sim.realism import load_realism

            profile = load_realism(realism or "dvrk")
        sc = load_scenario(scenario)
        shot = render(sc, seed, renderer, frames=2, tilt_fraction=0.0, realism=profile)
        vision = Vision(seed=seed, viewpoint=shot.T_world_camera[:3, 3], expected_pegs=sc.pegs)
        if not shot.clouds:
            raise fail("the camera delivered no frame.", EXIT_FAILED)
        t0 = time.perf_counter()
        vision.process(*shot.clouds[0], image=shot.images[0] if shot.images else None)
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = vision.process(*shot.clouds[-1])
        t_frame = time.perf_counter() - t0
        doc = _document(sc.name, seed, shot, res, t_first, t_frame)
        if as_json:
            print(json.dumps(doc))
        else:
            _print(doc)
        if not res.ok:
            raise typer.Exit(EXIT_FAILED)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(float(np.dot(a, b))), 0.0, 1.0))))


def _document(name: str, seed: int, shot: Any, res: Any, t_first: float, t_frame: float) -> dict[str, Any]:
    rings = {}
    for colour in RING_COLOURS:
        obs = res.rings[colour]
        d = obs.to_dict()
        truth = shot.truth.get(colour)
        d["in_view"] = truth is not None
        if truth is not None:
            d["true_centre"] = [float(x) for x in truth[0]]
            d["true_normal"] = [float(x) for x in truth[1]]
            if obs.retrieved:
                d["centre_error_mm"] = float(np.linalg.norm(obs.centre - truth[0]) * 1e3)
                d["normal_error_deg"] = _angle_deg(obs.normal, truth[1])
        d["correct"] = obs.retrieved == (truth is not None)
        rings[colour] = d
    pegs = {}
    for pname, peg in res.pegs.items():
        d = peg.to_dict()
        if pname in shot.pegs:
            d["position_error_mm"] = float(np.linalg.norm(peg.position[:2] - np.array(shot.pegs[pname])) * 1e3)
        pegs[pname] = d
    return {
        "scenario": name,
        "seed": seed,
        "renderer": shot.renderer,
        "realism": shot.realism if shot.renderer == "sim" else None,
        "calibration": shot.calibration,
        "status": res.status,
        "message": res.message,
        "first_frame_s": t_first,
        "frame_s": t_frame,
        "n_points": res.n_points,
        "missing_pegs": [p for p in shot.pegs if p not in res.pegs],
        "rings": rings,
        "pegs": pegs,
    }


def _print(doc: dict[str, Any]) -> None:
    console = Console()
    label = (
        "MuJoCo simulator camera"
        if doc["renderer"] == "sim"
        else "analytic ray-cast renderer (not the MuJoCo simulator)"
    )
    console.print(
        f"scenario {doc['scenario']}, seed {doc['seed']}, frame from the {label}: status {doc['status']}"
        + (f" ({doc['message']})" if doc["message"] else "")
    )
    if doc["renderer"] == "sim":
        cal = doc["calibration"]
        pose = (
            "the true camera pose (no calibration error in this profile)"
            if cal is None
            else f"the hand-eye estimate ({cal['poses']} views; {cal['translation_error_mm']:.2f} mm, "
            f"{cal['rotation_error_deg']:.2f} deg from the true pose; the nominal pose was "
            f"{cal['nominal_translation_error_mm']:.1f} mm, {cal['nominal_rotation_error_deg']:.2f} deg off)"
        )
        console.print(f"error model {doc['realism']}; camera pose: {pose}")
    console.print(
        f"{doc['n_points']} points; first frame {doc['first_frame_s'] * 1e3:.1f} ms, per frame {doc['frame_s'] * 1e3:.1f} ms"
    )
    t = Table(title="rings (centre error against ground truth)")
    for col in ("ring", "status", "centre (mm)", "err mm", "err deg", "rms mm", "pts"):
        t.add_column(col, no_wrap=True)
    notes = []
    for colour, r in doc["rings"].items():
        if r["status"] == "retrieved":
            t.add_row(
                colour,
                "found",
                _vec(r["centre"], 1e3, 1),
                f"{r.get('centre_error_mm', float('nan')):.3f}",
                f"{r.get('normal_error_deg', float('nan')):.2f}",
                f"{r['rms_mm']:.3f}",
                str(r["n_points"]),
            )
            if not r["in_view"]:
                notes.append(f"{colour}: found although the ground truth has it out of view")
        elif r["in_view"]:
            t.add_row(colour, "MISSED", "", "", "", "", "")
            notes.append(f"{colour}: in view by the ground truth but not retrieved ({r['reason']})")
        else:
            t.add_row(colour, "absent (correct)", "", "", "", "", "")  # not in the scene, or hidden
    console.print(t)
    for note in notes:
        console.print(note)
    t = Table(title="pegs")
    for col in ("peg", "colour", "position (mm)", "height (mm)", "error (mm)", "points"):
        t.add_column(col)
    for pname, p in doc["pegs"].items():
        t.add_row(
            pname,
            p["colour"],
            _vec(p["position"][:2], 1e3),
            f"{p['height'] * 1e3:.1f}",
            f"{p.get('position_error_mm', float('nan')):.3f}",
            str(p["n_points"]),
        )
    console.print(t)
    if doc["missing_pegs"]:
        console.print(f"pegs not found: {', '.join(doc['missing_pegs'])}")


def _vec(v: list[float], scale: float, digits: int = 2) -> str:
    return "(" + ", ".join(f"{x * scale:.{digits}f}" for x in v) + ")"

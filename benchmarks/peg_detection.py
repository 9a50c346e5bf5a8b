"""Peg and ring detection under the error model, with the true camera pose (issue 12).

``PYTHONPATH=src python benchmarks/peg_detection.py --scenes 10 [--profiles ideal dvrk harsh]``:
``complete`` is not among them; random scenarios ``autosurg.campaign.random_scenario(i)``,
i < scenes, each at world/camera seeds 0 and 1 (2 x scenes frames per profile). The camera
pose is the simulator's true one, so errors are perception's own (``autosurg perceive`` adds
the hand-eye calibration's). Runs on checkouts before the colour-image peg detector too (then
no image is passed). Prints one JSON object: per profile peg and ring detection rates and
centre errors (median, p95, max; mm) against the simulator's geoms and ring bodies.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import mujoco
import numpy as np

import autosurg.perception as perception
from autosurg.campaign import random_scenario
from autosurg.perception import Vision
from autosurg.sim.world import SimWorld
from autosurg.world import RING_COLOURS, Scenario

# None on the code before the colour-image peg detector (this script compares both)
CameraImage = getattr(perception, "CameraImage", None)


def frame(scenario: Scenario, seed: int, profile: str) -> dict[str, Any]:
    world = SimWorld(scenario, seed=seed, realism=profile)
    cam = world.camera(seed=seed)
    cam.T_world_camera = world.camera_transform()
    world.settle()
    fr = None
    for _ in range(20):
        fr = cam.capture()
        if fr is not None:
            break
    if fr is None:
        raise RuntimeError(f"seed {seed}: the camera gave no frame in 20 tries.")
    pts, cols = cam.point_cloud(fr)
    vision = Vision(seed=seed, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=scenario.pegs)
    kw = (
        {}
        if CameraImage is None
        else {"image": CameraImage(fr.rgb, fr.depth, cam.intrinsics.matrix(), cam.T_world_camera)}
    )
    res = vision.process(pts, cols, **kw)
    out: dict[str, Any] = {
        "pegs": 0,
        "pegs_found": 0,
        "peg_err": [],
        "missing": [],
        "rings": 0,
        "rings_found": 0,
        "ring_err": [],
    }
    m, d = world.model, world.data
    for name in scenario.pegs:
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"peg_{name}")
        out["pegs"] += 1
        if name in res.pegs:
            out["pegs_found"] += 1
            out["peg_err"].append(float(np.linalg.norm(res.pegs[name].position[:2] - d.geom_xpos[gid][:2]) * 1e3))
        else:
            out["missing"].append(name)
    for c in RING_COLOURS:
        if world.ring_in_view(c):
            out["rings"] += 1
            obs = res.rings[c]
            if obs.retrieved:
                out["rings_found"] += 1
                out["ring_err"].append(float(np.linalg.norm(obs.centre - world.ring_transform(c)[:3, 3]) * 1e3))
    cam.close()
    return out


def stats(errs: list[float]) -> dict:
    if not errs:
        return {}
    return {"median": float(np.median(errs)), "p95": float(np.percentile(errs, 95)), "max": float(np.max(errs))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--profiles", nargs="+", default=["ideal", "dvrk", "harsh"])
    args = ap.parse_args()
    doc: dict[str, Any] = {
        "command": f"benchmarks/peg_detection.py --scenes {args.scenes} --profiles {' '.join(args.profiles)}",
        "colour_image": CameraImage is not None,
    }
    for profile in args.profiles:
        agg: dict[str, Any] = {
            "pegs": 0,
            "pegs_found": 0,
            "peg_err": [],
            "missing": {},
            "rings": 0,
            "rings_found": 0,
            "ring_err": [],
        }
        for i in range(args.scenes):
            sc = random_scenario(i)
            for seed in (0, 1):
                f = frame(sc, seed, profile)
                for k in ("pegs", "pegs_found", "rings", "rings_found"):
                    agg[k] += f[k]
                agg["peg_err"] += f["peg_err"]
                agg["ring_err"] += f["ring_err"]
                for name in f["missing"]:
                    agg["missing"][name] = agg["missing"].get(name, 0) + 1
        doc[profile] = {
            "frames": 2 * args.scenes,
            "peg_detection": agg["pegs_found"] / max(agg["pegs"], 1),
            "pegs": agg["pegs"],
            "missing_pegs": agg["missing"],
            "peg_error_mm": stats(agg["peg_err"]),
            "ring_detection": agg["rings_found"] / max(agg["rings"], 1),
            "rings_in_view": agg["rings"],
            "ring_centre_error_mm": stats(agg["ring_err"]),
        }
    print(json.dumps(doc))


if __name__ == "__main__":
    main()

"""Accuracy figures of the simulator's error model (README "Simulator", issue 12).

Run from a worktree: ``PYTHONPATH=src python benchmarks/realism_figures.py [--seeds N]``.
Prints one JSON object with, per profile:

* ``tip_error_mm``: the static tip error (true tip vs forward kinematics of the readings)
  at 60 random reachable tool-down poses of the task workspace per arm and seed (any jaw
  heading), over ``--seeds`` seeds: min, median, 95th percentile, max;
* ``tip_error_physics_mm``: the same measured in the simulator (servo to the pose, settle,
  true tip vs the averaged readings: backlash and noise included), 8 poses per arm, 3 seeds;
* ``depth_rms_mm``: RMS of the depth residual to a plane of a flat surface at 0.16, 0.22 and
  0.30 m through the D435 stereo model, against ``rms_factor`` x Intel's formula;
* ``calibration``: hand-eye calibration in the episode's world (16 views, 3 seeds):
  board-point error of the estimate and of the nominal camera pose against the truth.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from autosurg.sim.kinematics import PSMKinematics
    from autosurg.sim.realism import RealismProfile

os.environ.setdefault("MUJOCO_GL", "egl")


def _stats(values: Sequence[float]) -> dict[str, float]:
    v = np.asarray(values, float)
    return {
        "min": round(float(v.min()), 3),
        "median": round(float(np.median(v)), 3),
        "p95": round(float(np.percentile(v, 95)), 3),
        "max": round(float(v.max()), 3),
        "n": int(v.size),
    }


def _poses(
    kin: PSMKinematics, side: float, pegs: np.ndarray, rng: np.random.Generator, n: int, clear: float = 0.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    from autosurg.sim.layout import tool_down_pose

    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        p = np.array([side * rng.uniform(0.01, 0.09), rng.uniform(-0.05, 0.05), rng.uniform(0.0015, 0.04)])
        if clear and np.min(np.linalg.norm(pegs - p[:2], axis=1)) < clear:
            continue
        T = tool_down_pose(p, rng.uniform(-np.pi, np.pi))
        try:
            out.append((T, kin.inverse(T)))
        except Exception:  # noqa: BLE001 - unreachable draws are drawn again
            continue
    return out


def tip_errors(profile: RealismProfile, seeds: int) -> dict[str, float]:
    from autosurg.sim.errors import draw_errors, static_tip_errors
    from autosurg.sim.layout import SceneLayout
    from autosurg.world.scene import DEFAULT_PEGS

    layout = SceneLayout()
    rng = np.random.default_rng(0)
    pegs = np.array(list(DEFAULT_PEGS.values()))
    errs: list[float] = []
    for seed in range(seeds):
        e = draw_errors(profile, layout, seed)
        for arm in ("psm1", "psm2"):
            side = -1.0 if layout.T_world_rcm[arm][0, 3] < 0 else 1.0
            pq = _poses(layout.kinematics(arm), side, pegs, rng, 60)
            T = np.array([p for p, _ in pq])
            q = np.array([x for _, x in pq])
            errs.extend(
                static_tip_errors(layout.T_world_rcm[arm], T, q, e.arms[arm].joint_offsets, e.arms[arm].rcm_offset)
                * 1e3
            )
    return _stats(errs)


def tip_errors_physics(profile: RealismProfile) -> dict[str, float]:
    from autosurg.sim import SimWorld
    from autosurg.world import Pose, parse_scenario

    empty = parse_scenario("rings:\n  red: hidden\n", default_name="empty")
    errs: list[float] = []
    for seed in range(3):
        world = SimWorld(empty, realism=profile, seed=seed)
        rng = np.random.default_rng(10 + seed)
        pegs = np.array(list(world.scenario.pegs.values()))
        for arm in ("psm1", "psm2"):
            side = -1.0 if world.layout.T_world_rcm[arm][0, 3] < 0 else 1.0
            for T, _ in _poses(world.arms_state[arm].kin, side, pegs, rng, 8, clear=0.012):
                world.arms[arm].servo_pose(Pose.from_matrix(T))
                world.step(0.35)
                believed, true = [], []
                for _ in range(20):
                    world.step(control_steps=1)
                    believed.append(world.arms[arm].measured_pose().position)
                    true.append(world.tool_tip(arm)[:3, 3])
                errs.append(float(np.linalg.norm(np.mean(true, axis=0) - np.mean(believed, axis=0))) * 1e3)
    return _stats(errs)


def depth_rms(profile: RealismProfile) -> dict[str, dict[str, float]]:
    from autosurg.interfaces import D435
    from autosurg.sim.stereo import NoiseBank, stereo_depth

    if profile.camera.model != "stereo":
        return {}
    out: dict[str, dict[str, float]] = {}
    rng = np.random.default_rng(1)
    shape = (D435.depth.height, D435.depth.width)
    bank = NoiseBank(shape, rng, profile.camera.correlation_px)
    v, u = np.mgrid[140:340, 300:548]
    for z in (0.16, 0.22, 0.30):
        res = []
        for _ in range(4):
            d = stereo_depth(np.full(shape, z, np.float32), D435, profile.camera, rng, bank)[140:340, 300:548].astype(
                float
            )
            ok = d > 0
            A = np.column_stack([u[ok], v[ok], np.ones(ok.sum())])
            coef, *_ = np.linalg.lstsq(A, d[ok], rcond=None)
            res.append(d[ok] - A @ coef)
        formula = profile.camera.rms_factor * D435.depth_rms(z, profile.camera.subpixel)
        out[f"{z:.2f}m"] = {
            "measured_mm": round(float(np.sqrt(np.mean(np.concatenate(res) ** 2))) * 1e3, 4),
            "formula_x_factor_mm": round(float(formula) * 1e3, 4),
        }
    return out


def calibration(profile: RealismProfile) -> dict[str, Any]:
    from autosurg.bench.handeye_sim import calibration_summary, run_sim_calibration
    from autosurg.sim import SimWorld
    from autosurg.world import load_scenario

    rows = []
    for seed in range(3):
        world = SimWorld(load_scenario("a"), seed=seed, calibration_target=True, realism=profile)
        rows.append(calibration_summary(run_sim_calibration(16, seed, world=world), world.layout.T_world_camera))
    keys = ("board_point_error_mm", "translation_error_mm", "rotation_error_deg", "nominal_board_point_error_mm")
    return {k: [r[k] for r in rows] for k in keys} | {
        "median_board_point_error_mm": statistics.median(r["board_point_error_mm"] for r in rows)
    }


def main() -> None:
    from autosurg.sim.realism import PROFILES

    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    out = {}
    for name in ("ideal", "dvrk", "harsh"):
        p = PROFILES[name]
        out[name] = {
            "tip_error_mm": tip_errors(p, args.seeds),
            "tip_error_physics_mm": tip_errors_physics(p),
            "depth_rms_mm": depth_rms(p),
            "calibration": calibration(p),
        }
    print(json.dumps({"benchmark": "realism_figures", "seeds": args.seeds, "results": out}, indent=1))


if __name__ == "__main__":
    main()

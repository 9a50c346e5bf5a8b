"""Calibration at start in the simulator, scored against its ground truth (rows
``calibration/<profile>`` of ``autosurg bench vision``; ``benchmarks/calibration_accuracy.py``
prints the full table).

One trial (:func:`calibration_trial`): a world of the profile with a target on each arm
(scenario ``a``: rings and pegs in view), :func:`autosurg.execution.calibration.calibrate_at_start`
through the interfaces, the targets taken off, the arms wrapped in their corrections; then
each arm is commanded, one after the other, to :data:`EVAL_POSES` grasp-like poses (tool
down, tip at a flat ring's grasp height 1.5 mm above the board, 10-90 mm from the centre
line, |y| <= 50 mm, any jaw heading, at least 12 mm from every peg axis and 15 mm from every
ring, the shaft 3 mm clear of the pegs; reached over the pegs and approached from 15 mm above
as a grasp is) and to the three hand-over holds, settles,
and its true tip (``world.tool_tip``) is compared with the commanded pose *in the frame
perception reports rings in*: a point the camera sees at the true position ``p`` is reported
at ``D p`` with ``D = T_world_camera(calibrated) T_world_camera(true)^-1``, so the residual
is ``D tip_true - p_commanded`` (vertical: its z component).

"Before": the same poses commanded to the uncorrected arm in the hand-eye camera's frame
(the status quo: the camera calibrated with PSM1 alone, ``D`` of the hand-eye estimate),
computed from the hidden offsets (static: nominal IK, then the true joints and remote
centre; no backlash), and the raw tip error (true tip against the readings' nominal
kinematics, world frame).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from autosurg.perception.handeye import pose_error
from autosurg.sim import SimClock
from autosurg.world import ARMS, load_scenario
from autosurg.world.scene import HANDOVER_POINT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

#: Grasp-like evaluation poses per arm (plus the three hand-over holds), and their clearances
#: (m): the tip from the peg axes and ring centres, the shaft from the peg surfaces.
EVAL_POSES = 16
PEG_CLEARANCE, RING_CLEARANCE, SHAFT_CLEARANCE = 0.012, 0.015, 0.003
#: Tip height of the moves between evaluation poses (m): 10 mm over the peg tops.
TRAVEL_HEIGHT = 0.035
#: Seeds per profile of the ``bench vision`` rows, and the first seed.
SEEDS, SEED0 = 5, 4000
PROFILES = ("ideal", "dvrk", "harsh")


def _tool_down(p: np.ndarray, heading: float) -> np.ndarray:
    from autosurg.sim.layout import tool_down_pose

    return tool_down_pose(np.asarray(p, float), heading)


def shaft_clear(world: Any, arm: str, T: np.ndarray, clearance: float = SHAFT_CLEARANCE) -> bool:
    """The instrument's shaft, from the wrist of pose ``T`` (4, 4) up to the arm's remote
    centre, keeps ``clearance`` (m) from every peg's surface (the shaft is 4.2 mm thick)."""
    from autosurg.awareness.geometry import segment_distance
    from autosurg.sim.kinematics import JAW_LENGTH, PSM_DH
    from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

    wrist = T[:3, 3] - (JAW_LENGTH + PSM_DH[5][2]) * T[:3, 2]
    rcm = world.layout.T_world_rcm[arm][:3, 3]
    return all(
        segment_distance(wrist, rcm, np.array([x, y, 0.0]), np.array([x, y, PEG_HEIGHT]))
        > PEG_RADIUS + 0.0042 + clearance
        for x, y in world.scenario.pegs.values()
    )


def evaluation_poses(world: Any, arm: str, rng: np.random.Generator, n: int = EVAL_POSES) -> list[np.ndarray]:
    """Grasp-like poses ``T_world_tip`` (4, 4) of ``arm`` (see the module docstring), the last
    three the hand-over holds."""
    kin = world.arms_state[arm].kin
    side = -1.0 if world.layout.T_world_rcm[arm][0, 3] < 0 else 1.0
    pegs = np.array(list(world.scenario.pegs.values()))
    rings = np.array([world.ring_transform(c)[:2, 3] for c in world.scenario.rings if world.ring_in_play(c)]).reshape(
        -1, 2
    )
    out: list[np.ndarray] = []
    for _ in range(200 * n):  # draw budget
        if len(out) == n:
            break
        p = np.array([side * rng.uniform(0.01, 0.09), rng.uniform(-0.05, 0.05), RING_TUBE_RADIUS])
        if np.min(np.linalg.norm(pegs - p[:2], axis=1)) < PEG_CLEARANCE or (
            len(rings) and np.min(np.linalg.norm(rings - p[:2], axis=1)) < RING_CLEARANCE
        ):
            continue
        if not shaft_clear(world, arm, _tool_down(p, 0.0)):
            continue
        T = _tool_down(p, rng.uniform(-np.pi, np.pi))
        if kin.reachable(T) and kin.reachable(_lifted(T)):
            out.append(T)
    c = np.asarray(HANDOVER_POINT, float)
    for a in (0.0, np.pi / 2, -np.pi / 2):
        out.append(_tool_down(c + RING_MAJOR_RADIUS * np.array([side * np.cos(a), np.sin(a), 0.0]), np.pi / 2 + a))
    return out


def _lifted(T: np.ndarray, dz: float = 0.015) -> np.ndarray:
    """``T`` (4, 4) raised by ``dz`` (m)."""
    U = T.copy()
    U[2, 3] += dz
    return U


def _at_least(T: np.ndarray, z: float | None = None) -> np.ndarray:
    """``T`` (4, 4) raised to a tip height of at least ``z`` (m, default :data:`TRAVEL_HEIGHT`)."""
    U = T.copy()
    U[2, 3] = max(U[2, 3], TRAVEL_HEIGHT if z is None else z)
    return U


def _static_before(world: Any, arm: str, T: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground truth without physics: where the uncorrected arm's true tip lands for a
    command ``T`` (nominal IK, true joints and remote centre), as (error in the frame of
    ``D``, raw world-frame error against the readings' belief) (m, (3,) each)."""
    from autosurg.sim.kinematics import forward_kinematics

    e = world.errors.arms[arm]
    kin = world.arms_state[arm].kin
    q = kin.inverse(T)
    tip = world.layout.T_world_rcm[arm] @ forward_kinematics(q + e.joint_offsets)
    p = tip[:3, 3] + e.rcm_offset
    return D[:3, :3] @ p + D[:3, 3] - T[:3, 3], p - T[:3, 3]


def _stats(values: Sequence[float] | np.ndarray) -> dict[str, float]:
    v = np.abs(np.asarray(values, float)) * 1e3
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def calibration_trial(
    profile: Any, seed: int, *, scenario: str = "a", eval_poses: int = EVAL_POSES, prior: Any = None
) -> dict[str, Any]:
    """One calibration and its evaluation (see the module docstring); plain data, m -> mm.
    ``prior``: the solver's :class:`~autosurg.perception.arm_calibration.OffsetPrior`
    (``OffsetPrior(play=False)``: the cables' play not modelled)."""
    from autosurg.bench.handeye_sim import BOARD_POINTS, SIM_TARGET
    from autosurg.execution.arm_correction import psm_kinematics
    from autosurg.execution.calibration import calibrate_at_start
    from autosurg.execution.calibration_motion import settle
    from autosurg.sim import SimWorld

    wall0 = time.perf_counter()
    world = SimWorld(load_scenario(scenario), seed=seed, realism=profile, calibration_target="both")
    camera = world.camera(seed=seed)
    clock = SimClock(world)
    try:
        cal = calibrate_at_start(
            world.arms,
            camera,
            clock,
            psm_kinematics(world.layout.T_world_rcm),
            target=SIM_TARGET,
            seed=seed,
            prior=prior,
        )
    finally:
        camera.close()
    cal_wall = time.perf_counter() - wall0
    world.remove_calibration_target()
    X_true = world.camera_transform()
    D = cal.T_world_camera @ np.linalg.inv(X_true)
    D_he = cal.T_world_camera_hand_eye @ np.linalg.inv(X_true)
    arms = cal.wrap(world.arms)
    rng = np.random.default_rng([seed, 77])
    per_arm = {}
    for a in ARMS:
        after_l: list[np.ndarray] = []
        before_l: list[np.ndarray] = []
        raw_l: list[np.ndarray] = []
        settled = 0
        for T in evaluation_poses(world, a, rng, eval_poses):
            # over the pegs (35 mm up), then down to the pose as a grasp approaches it
            settle(arms, {a: _at_least(arms[a].measured_pose().as_matrix())}, clock)
            settle(arms, {a: _at_least(T)}, clock)
            settle(arms, {a: _lifted(T)}, clock)
            settled += all(settle(arms, {a: T}, clock).values())
            tip = world.tool_tip(a)[:3, 3]
            after_l.append(D[:3, :3] @ tip + D[:3, 3] - T[:3, 3])
            b, r = _static_before(world, a, T, D_he)
            before_l.append(b)
            raw_l.append(r)
        after, before, raw = np.array(after_l), np.array(before_l), np.array(raw_l)  # (n, 3) m
        c = cal.solution.arms[a]
        per_arm[a] = {
            "after_mm": _stats(np.linalg.norm(after, axis=1)),
            "after_vertical_mm": _stats(after[:, 2]),
            "before_mm": _stats(np.linalg.norm(before, axis=1)),
            "before_vertical_mm": _stats(before[:, 2]),
            "raw_tip_error_mm": _stats(np.linalg.norm(raw, axis=1)),
            "expected_tip_sd_mm": c.tip_sd[1] * 1e3,
            "expected_tip_sd_vertical_mm": c.tip_sd_vertical[1] * 1e3,
            "residual_rms_mm": c.rms * 1e3,
            "poses": len(after),
            "settled": settled,
            "joint_offset_error": _joint_errors(c.joint_offsets - world.errors.arms[a].joint_offsets),
            "rcm_offset_error_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset - world.errors.arms[a].rcm_offset],
            "_after": after,
            "_before": before,
        }
    cam_mm, cam_trans, cam_rot = pose_error(cal.T_world_camera, X_true, BOARD_POINTS)
    he_mm, he_trans, he_rot = pose_error(cal.T_world_camera_hand_eye, X_true, BOARD_POINTS)
    return {
        "profile": getattr(profile, "name", str(profile)),
        "seed": seed,
        "arms": per_arm,
        "camera_board_point_error_mm": cam_mm,
        "camera_translation_error_mm": cam_trans,
        "camera_rotation_error_deg": cam_rot,
        "hand_eye_board_point_error_mm": he_mm,
        "hand_eye_translation_error_mm": he_trans,
        "sim_time_s": cal.sim_time_s,
        "calibration_wall_s": cal_wall,
        "solve_s": cal.solve_s,
        "views": cal.views,
        "visited": cal.visited,
        "plane": cal.plane is not None,
    }


def _joint_errors(v: np.ndarray) -> list[float]:
    return [round(float(x * 1e3 if i == 2 else np.degrees(x)), 4) for i, x in enumerate(v)]


def summarise(name: str, trials: list[dict[str, Any]]) -> dict[str, Any]:
    """One row ``name`` over ``trials``: medians of the per-trial camera and time figures
    (and the largest simulated time); tip figures pooled over every pose of every trial, per arm."""
    row: dict[str, Any] = {
        "name": name,
        "median_s": statistics.median(t["calibration_wall_s"] for t in trials),
        "runs": len(trials),
        "seeds": [t["seed"] for t in trials],
        "sim_time_s": statistics.median(t["sim_time_s"] for t in trials),
        "sim_time_max_s": max(t["sim_time_s"] for t in trials),
        "solve_median_s": statistics.median(t["solve_s"] for t in trials),
        "camera_board_point_error_mm": statistics.median(t["camera_board_point_error_mm"] for t in trials),
        "camera_translation_error_mm": statistics.median(t["camera_translation_error_mm"] for t in trials),
        "camera_rotation_error_deg": statistics.median(t["camera_rotation_error_deg"] for t in trials),
        "hand_eye_board_point_error_mm": statistics.median(t["hand_eye_board_point_error_mm"] for t in trials),
    }
    for a in ARMS:
        after = np.concatenate([t["arms"][a]["_after"] for t in trials])
        before = np.concatenate([t["arms"][a]["_before"] for t in trials])
        for key, v in (
            ("tip_error", np.linalg.norm(after, axis=1)),
            ("tip_error_vertical", after[:, 2]),
            ("before_tip_error", np.linalg.norm(before, axis=1)),
            ("before_tip_error_vertical", before[:, 2]),
        ):
            s = _stats(v)
            for stat in ("median", "p95", "max"):
                row[f"{a}_{key}_{stat}_mm"] = round(s[stat], 4)
        row[f"{a}_expected_tip_sd_vertical_mm"] = round(
            max(t["arms"][a]["expected_tip_sd_vertical_mm"] for t in trials), 4
        )
        row[f"{a}_poses"] = int(len(after))
    return row


def calibration_rows(
    profiles: tuple = PROFILES,
    seeds: int = SEEDS,
    seed0: int = SEED0,
    console: Any = None,
    prior: Any = None,
    suffix: str = "",
) -> list[dict[str, Any]]:
    """Rows ``calibration/<profile><suffix>`` over ``seeds`` seeds each (``prior``: see
    :func:`calibration_trial`)."""
    rows = []
    for p in profiles:
        trials = []
        for k in range(seeds):
            trials.append(calibration_trial(p, seed0 + k, prior=prior))
            if console is not None:
                t = trials[-1]
                console.print(
                    f"  calibration/{p}: seed {t['seed']}, camera {t['camera_board_point_error_mm']:.3f} mm, "
                    f"psm1 {t['arms']['psm1']['after_mm']['median']:.3f} mm, psm2 {t['arms']['psm2']['after_mm']['median']:.3f} mm, "
                    f"{t['sim_time_s']:.1f} s simulated"
                )
        rows.append(summarise(f"calibration/{getattr(p, 'name', str(p))}{suffix}", trials))
    return rows


__all__ = ["calibration_rows", "calibration_trial", "evaluation_poses", "shaft_clear", "summarise"]

"""Calibrate at start: the camera's pose and every arm's kinematic correction, measured in the
episode's own world through the hardware interfaces.

:func:`calibrate_at_start` needs only :mod:`autosurg.interfaces` (arms that report their
joints, a depth camera, a clock) and the arms' nominal kinematics as callables
(:class:`~.arm_correction.ArmKinematics`), so the same code runs on the simulator and on a
dVRK. With a four-sphere target on each tool (:class:`autosurg.perception.handeye.SphereTarget`,
placed in the tool-tip frame), it

1. moves both arms at once, pose after pose (:class:`~.calibration_motion.PoseChooser`:
   well spread, reachable, the target in view, the tips apart), and at each waits until
   the readings are still at the commanded pose (:func:`~.calibration_motion.settle`),
   captures a frame, averages the joint readings over
   :data:`~.calibration_motion.READINGS_AVERAGED` control cycles, and finds each arm's
   spheres in the part of the cloud nearer to that arm's predicted target than to the
   other's (:func:`split_by_target`); after each view the camera estimate that predicts the
   targets is updated (absolute orientation of every sphere seen so far against the
   nominal kinematics);
2. fits the board plane in the first frame (the world's z = 0: it fixes the gauge's height
   and tilt), initialises the camera from the hand-eye solution of the first arm's views
   (:func:`autosurg.perception.handeye.calibrate_hand_eye`) and solves the joint calibration
   (:func:`autosurg.perception.arm_calibration.solve_joint_calibration`);
3. rejects it when :func:`~autosurg.perception.arm_calibration.plausibility_problems` finds
   a reason (raises :class:`CalibrationFailed`, a :class:`~.errors.RunFailure`), else sets
   ``camera.T_world_camera`` to the calibrated pose and returns the :class:`Calibration`,
   whose :meth:`Calibration.wrap` gives the corrected arms (:class:`~.arm_correction.CorrectedArm`);
4. sends the arms back to where they started.

The expected accuracy is reported at :func:`~.calibration_motion.task_check_joints`
(grasp-like poses over each arm's half and the hand-over holds). Time: see README
"Calibration at start" (measured by ``benchmarks/calibration_accuracy.py``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from autosurg.perception.arm_calibration import (
    PLAY_JOINTS,
    ArmView,
    BoardPlane,
    CalibrationRejected,
    JointCalibration,
    OffsetPrior,
    PlausibilityLimits,
    plausibility_problems,
    solve_joint_calibration,
)
from autosurg.perception.handeye import (
    MIN_POSES,
    SphereTarget,
    calibrate_hand_eye,
    camera_points,
    kabsch,
    target_centres,
    target_pose,
)
from autosurg.world import InputError

from .arm_correction import ArmCorrection, ArmKinematics, CorrectedArm
from .calibration_motion import (
    MARGIN_KNOWN_PX,
    MARGIN_NOMINAL_PX,
    PoseChooser,
    approach,
    average_joints,
    capture,
    move,
    settle,
    task_check_joints,
)
from .errors import RunFailure

#: Views wanted per arm (each with at least three spheres found; 10, the hand-eye's
#: minimum, are enough when the poses in view run out), and the most poses visited.
VIEWS_PER_ARM = 12
MAX_POSES = 30
#: Views before the camera estimate that predicts the targets takes its orientation from
#: them (fewer: its position only).
ROTATION_VIEWS = 4
#: Simulated-time budget (s) for the motion and capture.
TIME_BUDGET = 20.0
#: Joints whose play the calibration measures (the perception model's PLAY_JOINTS).
PLAY_MASK = np.isin(np.arange(6), PLAY_JOINTS)
#: Vertical tolerance the calibrated tip must meet at a grasp (m): a tool higher than
#: r sin(atan mu) = 0.77 mm over the tube's top misses it (README "Simulator", grasp tolerances).
GRASP_HEIGHT_TOLERANCE = 0.77e-3


class CalibrationFailed(RunFailure):
    """The calibration at start could not be made or was rejected (kind ``calibration``);
    ``result`` is the rejected solution when there was one."""

    def __init__(self, message: str, result: JointCalibration | None = None) -> None:
        super().__init__("calibration", message)
        self.result = result


def split_by_target(points: np.ndarray, predicted: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Point indices per arm: the points (N, 3) nearer to that arm's predicted target centre
    (3,), camera frame, than to any other arm's. An error of the camera estimate moves every
    prediction about alike, so the split holds while the targets are far apart compared
    with the arms' own errors."""
    names = list(predicted)
    if len(names) == 1:
        return {names[0]: np.arange(len(points))}
    pts = np.asarray(points, dtype=float)
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    # per arm the distances as np.linalg.norm computes them (the same floats), without its
    # (N, arms, 3) temporaries: a frame has ~300k points and this ran 12 times per calibration
    nearest = np.zeros(len(pts), dtype=np.intp)
    best = None
    for i, a in enumerate(names):
        c = np.asarray(predicted[a], dtype=float)
        dx, dy, dz = x - c[0], y - c[1], z - c[2]
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        if best is None:
            best = d
        else:
            closer = d < best  # strictly: a tie stays with the first arm, as argmin does
            nearest[closer] = i
            best = np.where(closer, d, best)
    return {a: np.flatnonzero(nearest == i) for i, a in enumerate(names)}


# --------------------------------------------------------------------------- the calibration
@dataclass
class Calibration:
    """The calibration at start: what was measured, what it changed.

    Attributes
    ----------
    solution : the joint calibration (camera and per-arm estimates, residuals, accuracy)
    corrections : arm -> :class:`ArmCorrection` (what :meth:`wrap` applies)
    T_world_camera_before : (4, 4) the camera pose perception used before
    views : arm -> views used; ``visited`` poses visited (pairs); ``unsettled`` arm-poses that
        did not settle within the budget (captured anyway)
    plane : the board plane found in the first frame (None: the gauge came from the prior alone)
    T_world_camera_hand_eye, hand_eye_rms : (4, 4) the hand-eye solution that initialised the
        camera (the first arm's believed frame) and its residual RMS (m)
    sim_time_s, wall_time_s, solve_s : simulated time of the whole calibration (motion,
        capture, the return to the start poses), its wall time, wall time of the solvers
    """

    solution: JointCalibration
    corrections: dict[str, ArmCorrection]
    kinematics: dict[str, ArmKinematics]
    T_world_camera_before: np.ndarray
    views: dict[str, int]
    visited: int
    unsettled: int
    plane: BoardPlane | None
    T_world_camera_hand_eye: np.ndarray
    hand_eye_rms: float
    sim_time_s: float
    wall_time_s: float
    solve_s: float
    seed: int
    arm_views: list[ArmView] = field(default_factory=list, repr=False)

    @property
    def T_world_camera(self) -> np.ndarray:
        return self.solution.T_world_camera

    def wrap(self, arms: Mapping[str, Any]) -> dict[str, Any]:
        """The arms seen through their corrections (:class:`CorrectedArm`); arms without a
        correction are returned as they are."""
        return {
            a: CorrectedArm(arm, self.corrections[a], self.kinematics[a]) if a in self.corrections else arm
            for a, arm in arms.items()
        }

    def describe(self) -> dict[str, Any]:
        """Plain data for the episode log and the report: what was measured (views, residuals,
        estimated offsets, expected accuracy) and what was changed (the camera pose, the
        corrections). Nothing here comes from ground truth."""
        s = self.solution
        D = s.T_world_camera @ np.linalg.inv(self.T_world_camera_before)
        arms = {}
        for a, c in s.arms.items():
            arms[a] = {
                "views": c.views,
                "spheres": c.spheres,
                "dropped_views": list(c.dropped),
                "residual_rms_mm": round(c.rms * 1e3, 4),
                "residual_max_mm": round(c.max_residual * 1e3, 4),
                "joint_offsets": _joint_dict(c.joint_offsets),
                "joint_offsets_sd": _joint_dict(c.joint_offsets_sd),
                "rcm_offset_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset],
                "rcm_offset_sd_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset_sd],
                "expected_tip_sd_mm": {"median": round(c.tip_sd[0] * 1e3, 4), "max": round(c.tip_sd[1] * 1e3, 4)},
                "expected_tip_sd_vertical_mm": {
                    "median": round(c.tip_sd_vertical[0] * 1e3, 4),
                    "max": round(c.tip_sd_vertical[1] * 1e3, 4),
                },
            }
        return {
            "measured": {
                "views": dict(self.views),
                "poses_visited": self.visited,
                "unsettled": self.unsettled,
                "board_plane": self.plane is not None,
                "hand_eye_rms_mm": round(self.hand_eye_rms * 1e3, 4),
                "residual_rms_mm": round(s.rms * 1e3, 4),
                "arms": arms,
                "camera_sd": {
                    "rotation_deg": [round(float(np.degrees(v)), 5) for v in s.camera_sd[:3]],
                    "position_mm": [round(float(v) * 1e3, 4) for v in s.camera_sd[3:]],
                },
                "sim_time_s": round(self.sim_time_s, 3),
                "wall_time_s": round(self.wall_time_s, 3),
                "solve_s": round(self.solve_s, 3),
                "seed": self.seed,
            },
            "changed": {
                "camera_pose": {
                    "T_world_camera": np.round(s.T_world_camera, 6).tolist(),
                    "moved_mm": round(float(np.linalg.norm(D[:3, 3])) * 1e3, 3),
                    "turned_deg": round(float(np.degrees(Rotation.from_matrix(D[:3, :3]).magnitude())), 4),
                },
                "corrections": sorted(self.corrections),
                "note": "perception uses the calibrated camera pose; the listed arms are commanded and read through "
                "their kinematic correction (joint offsets and remote-centre offset above)",
            },
        }


def _joint_dict(v: np.ndarray) -> dict[str, float]:
    from autosurg.perception.arm_calibration import JOINT_LABELS

    return {
        (f"{n}_mm" if i == 2 else f"{n}_deg"): round(float(v[i] * 1e3 if i == 2 else np.degrees(v[i])), 5)
        for i, n in enumerate(JOINT_LABELS)
    }


def board_plane(points_camera: np.ndarray, X: np.ndarray, seed: int) -> BoardPlane | None:
    """The board's plane (camera frame) in a camera-frame cloud (N, 3), searched among the
    points that the camera pose ``X`` (4, 4) puts over the board's inner part (70 x 45 mm of
    its 100 x 70 mm half-sizes: ``X`` may be a few millimetres off) within 15 mm of z = 0
    (RANSAC, then SVD on its inliers), or None."""
    from autosurg.perception.scene import fit_base_plane

    world = points_camera @ X[:3, :3].T + X[:3, 3]
    sel = (np.abs(world[:, 0]) < 0.07) & (np.abs(world[:, 1]) < 0.045) & (np.abs(world[:, 2]) < 0.015)
    pts = points_camera[sel]
    if len(pts) > 20000:
        pts = pts[np.random.default_rng(seed).choice(len(pts), 20000, replace=False)]
    plane = fit_base_plane(
        pts, seed=seed, up=X[:3, :3].T @ np.array([0.0, 0.0, 1.0]), max_tilt_deg=10.0, min_support=0.5
    )
    return None if plane is None else BoardPlane(plane.normal, plane.offset)


def nominal_camera(
    views: list[ArmView],
    kinematics: Mapping[str, ArmKinematics],
    target: SphereTarget,
    Y: np.ndarray,
    rotation: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """``T_world_camera`` (4, 4) by absolute orientation (Kabsch) of every sphere seen against
    where the nominal kinematics put it, and the residual RMS (m): good to the arms' few
    millimetres of error once the views span the workspace. With ``rotation`` (3, 3) only
    the position is fitted (a view or two: the orientation of one small target carries the
    tool's own orientation error, a degree or more)."""
    model = target.model()
    seen, placed = [], []
    for v in views:
        T = kinematics[v.arm].nominal_tip(v.joints) @ Y
        for c, m in v.centres.items():
            seen.append(m)
            placed.append(T[:3, :3] @ model[c] + T[:3, 3])
    src, dst = np.array(seen), np.array(placed)
    if rotation is None:
        X = kabsch(src, dst)
    else:
        X = np.eye(4)
        X[:3, :3] = rotation
        X[:3, 3] = dst.mean(axis=0) - rotation @ src.mean(axis=0)
    r = src @ X[:3, :3].T + X[:3, 3] - dst
    return X, float(np.sqrt(np.mean(r**2)))


def initial_camera(
    views: list[ArmView], kinematics: Mapping[str, ArmKinematics], target: SphereTarget, Y: np.ndarray
) -> tuple[np.ndarray, float]:
    """The camera from the hand-eye solution of the first arm's views (its believed frame),
    or :func:`nominal_camera` when those views are too few or do not rotate enough; with
    its residual RMS (m)."""
    first = views[0].arm
    mine = [v for v in views if v.arm == first]
    try:
        # a view whose spheres do not fix the target's pose (fewer than 3 of the model's) says nothing here
        posed = [(v, P) for v in mine if (P := target_pose(dict(v.centres), target)) is not None]
        res = calibrate_hand_eye(
            [kinematics[first].nominal_tip(v.joints) for v, _ in posed],
            [P for _, P in posed],
            [dict(v.centres) for v, _ in posed],
            target=target,
        )
        return res.T_world_camera, res.rms
    except InputError:
        return nominal_camera(views, kinematics, target, Y)


def calibrate_at_start(
    arms: Mapping[str, Any],
    camera: Any,
    clock: Any,
    kinematics: Mapping[str, ArmKinematics],
    *,
    target: SphereTarget,
    T_tool_target: np.ndarray | None = None,
    seed: int = 0,
    log: Any = None,
    views_per_arm: int = VIEWS_PER_ARM,
    time_budget: float = TIME_BUDGET,
    prior: OffsetPrior | None = None,
    limits: PlausibilityLimits | None = None,
    return_to_start: bool = True,
) -> Calibration:
    """Calibrate the camera and the arms of ``kinematics`` (each carrying ``target``) at the
    start of an episode (see the module docstring).

    Parameters
    ----------
    arms : name -> arm (``JointArm``: ``measured_joints`` needed); the arms calibrated are
        those of ``kinematics``, all moved at once
    camera : ``DepthCamera``; its ``T_world_camera`` is the prediction until the solve and
        the calibrated pose after it
    clock : ``Clock`` (``time``, ``step()``)
    kinematics : name -> nominal :class:`ArmKinematics`
    target : each arm's sphere layout; ``T_tool_target`` (4, 4, default identity) places it
        in the tool-tip frame
    seed : seeds the calibration poses and the plane's RANSAC (recorded in the result)
    log : an episode log (``write(event, t, **fields)``): one ``calibration`` record
    views_per_arm : views wanted per arm (>= 10, the hand-eye's minimum); when the poses
        in view or the time run out first, 10 are enough
    time_budget : s of (simulated) time for the motion and capture
    prior, limits : the solver's gauge prior and the rejection limits (defaults: their
        documented sizes, the vertical tip limit a third of :data:`GRASP_HEIGHT_TOLERANCE`)

    Raises
    ------
    InputError
        bad arguments (an arm without a model, too few views asked for).
    CalibrationFailed
        too few views of an arm within the budget, or a rejected solution (one sentence why).
    """
    wall0 = time.perf_counter()
    names = list(kinematics)
    missing = [a for a in names if a not in arms]
    if missing or not names:
        raise InputError(
            f"Expected a kinematic model for each arm to calibrate, all among the arms {sorted(arms)}, got {names}."
        )
    if views_per_arm < MIN_POSES:
        raise InputError(f"Expected at least {MIN_POSES} views per arm, got {views_per_arm}.")
    Y = np.eye(4) if T_tool_target is None else np.asarray(T_tool_target, float)
    model = target.model()
    points_tool = np.array([Y[:3, :3] @ p + Y[:3, 3] for p in model.values()])
    X_before = np.array(camera.T_world_camera, float)
    X_pred = X_before  # the camera estimate that predicts where the targets are
    t0 = clock.time
    starts = {a: arms[a].measured_pose().as_matrix() for a in names}
    choosers = {
        a: PoseChooser(kinematics[a], points_tool, camera.intrinsics, seed + 17 * i) for i, a in enumerate(names)
    }
    views: list[ArmView] = []
    count = {a: 0 for a in names}
    visited = unsettled = 0
    first_cloud: np.ndarray | None = None
    # the play's side at each view, made known by ending each motion in a drawn direction
    play = (prior is None or prior.play) and all(callable(getattr(arms[a], "servo_joints", None)) for a in names)
    rng = np.random.default_rng([seed, 0xCA1])
    direction = {a: np.zeros(6) for a in names}
    while visited < MAX_POSES and clock.time - t0 < time_budget:
        goals: dict[str, np.ndarray] = {}
        # once a view has placed the camera, its estimate is better than the nominal pose
        tries = (
            ((X_pred, MARGIN_KNOWN_PX),)
            if len(views) >= ROTATION_VIEWS
            else ((X_pred, MARGIN_KNOWN_PX if views else MARGIN_NOMINAL_PX), (X_before, MARGIN_NOMINAL_PX))
        )
        for X_try, margin in tries:
            for a in names:
                if count[a] < views_per_arm and a not in goals:
                    T = choosers[a].next(
                        X_try,
                        margin,
                        np.asarray(arms[a].measured_joints(), float),
                        # the other arms' goals, and where they stand (an arm given no
                        # new pose this round stays there)
                        avoid=[G[:3, 3] for G in goals.values()]
                        + [arms[b].measured_pose().position for b in names if b != a and b not in goals],
                    )
                    if T is not None:
                        goals[a] = T
            if goals:
                break
        if not goals:
            break
        if play:  # straight to the pose, the last step in a drawn direction
            move(arms, goals, clock)
            for a in goals:
                direction[a] = np.where(PLAY_MASK, rng.choice([-1.0, 1.0], 6), 0.0)
            done, q = approach(arms, {a: direction[a] for a in goals}, clock)
            frame = capture(camera, clock)  # the readings of the still window just before
        else:
            done = settle(arms, goals, clock)
            frame = capture(camera, clock)
            q = average_joints(arms, list(goals), clock)
        for a in names:  # an arm that stayed where it was: one reading places its target
            q.setdefault(a, np.asarray(arms[a].measured_joints(), float))
        visited += 1
        unsettled += sum(not ok for ok in done.values())
        if frame is None:
            continue
        pts, cols = camera_points(frame, camera.intrinsics)
        first_cloud = pts if first_cloud is None else first_cloud
        predicted = {}
        for a in names:  # every target in view, those of arms that stayed where they were too
            T = kinematics[a].nominal_tip(q[a])
            predicted[a] = X_pred[:3, :3].T @ (T[:3, :3] @ points_tool.mean(axis=0) + T[:3, 3] - X_pred[:3, 3])
        for a, idx in split_by_target(pts, predicted).items():
            if a not in goals:
                continue  # a view it already gave
            centres = target_centres(pts[idx], cols[idx], target=target)
            if len(centres) >= 3:
                views.append(ArmView(a, q[a], centres, direction[a].copy() if play else None))
                count[a] += 1
        if views:
            few = len(views) < ROTATION_VIEWS
            X_pred = nominal_camera(views, kinematics, target, Y, X_before[:3, :3] if few else None)[0]
    sim_time = clock.time - t0
    short = [a for a in names if count[a] < min(MIN_POSES, views_per_arm)]
    if short:
        seen = " and ".join(f"of {a} in {count[a]}" for a in names)
        raise CalibrationFailed(
            f"the calibration saw the target {seen} of the {visited} poses visited within {sim_time:.1f} s; "
            f"{MIN_POSES} views per arm are needed."
        )
    if first_cloud is None:  # only with no arm to calibrate: every view comes with a frame
        raise CalibrationFailed(f"the calibration got no camera frame in the {visited} poses visited.")
    t1 = time.perf_counter()
    plane = board_plane(first_cloud, X_pred, seed)  # the board found with the views' camera estimate
    X0, he_rms = initial_camera(views, kinematics, target, Y)
    checks = {a: task_check_joints(kinematics[a]) for a in names}
    models = {a: kinematics[a].model() for a in names}
    limits = limits or PlausibilityLimits(max_tip_sd_vertical=GRASP_HEIGHT_TOLERANCE / 3)
    try:
        sol = solve_joint_calibration(
            views, models, target, X0, T_tool_target=Y, prior=prior, plane=plane, check_joints=checks
        )
    except CalibrationRejected as exc:
        raise CalibrationFailed(f"calibration rejected: {exc}", exc.result) from None
    solve_s = time.perf_counter() - t1
    problems = plausibility_problems(sol, prior, limits)
    corrections = {
        a: ArmCorrection(a, c.joint_offsets.copy(), c.T_world_rcm.copy(), c.half_play.copy(), direction[a].copy())
        for a, c in sol.arms.items()
    }
    cal = Calibration(
        sol,
        corrections,
        {a: kinematics[a] for a in names},
        X_before,
        dict(count),
        visited,
        unsettled,
        plane,
        X0,
        he_rms,
        sim_time,
        0.0,
        solve_s,
        seed,
        views,
    )
    if problems:
        if log is not None:
            log.write("calibration", clock.time, accepted=False, reason=problems[0], **cal.describe()["measured"])
        raise CalibrationFailed(f"calibration rejected: {problems[0]}", sol)
    camera.T_world_camera = sol.T_world_camera.copy()
    if return_to_start:
        settle(arms, starts, clock)
        if play:  # the corrected arms start from a known side of the play
            for a in names:
                direction[a] = np.where(PLAY_MASK, 1.0, 0.0)
            approach(arms, direction, clock)
    for a in names:
        corrections[a] = dataclasses.replace(corrections[a], direction=direction[a].copy() if play else np.zeros(6))
    cal.sim_time_s = clock.time - t0
    cal.wall_time_s = time.perf_counter() - wall0
    if log is not None:
        log.write("calibration", clock.time, accepted=True, **cal.describe())
    return cal


__all__ = [
    "Calibration",
    "CalibrationFailed",
    "GRASP_HEIGHT_TOLERANCE",
    "MAX_POSES",
    "TIME_BUDGET",
    "VIEWS_PER_ARM",
    "board_plane",
    "calibrate_at_start",
    "initial_camera",
    "nominal_camera",
    "split_by_target",
]

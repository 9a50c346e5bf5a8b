"""Calibrate at start: the camera's pose and every arm's kinematic correction, measured in the
episode's own world through the hardware interfaces.

:func:`calibrate_at_start` needs only :mod:`autosurg.interfaces` (arms that report their
joints, a depth camera, a clock) and the arms' nominal kinematics as callables
(:class:`~.arm_correction.ArmKinematics`), so the same code runs on the simulator and on a
dVRK. With a four-sphere target on each tool (:class:`autosurg.perception.handeye.SphereTarget`,
placed in the tool-tip frame), it

1. moves both arms at once through well-spread reachable poses (:func:`calibration_poses`:
   tool tips 15-65 mm from the centre line over each arm's own half, 35-60 mm above the
   board, i.e. 10 mm above the peg tops and 30 mm above the rings, the tool tilted 10-35 deg,
   rolled freely; the two tips at least :data:`MIN_TIP_SEPARATION` apart), visited in a
   short tour;
2. at each, waits until the readings are still at the commanded pose
   (:func:`settle`), captures a frame, averages the joint readings over
   :data:`READINGS_AVERAGED` control cycles, and finds each arm's spheres in the part of the
   cloud nearer to that arm's predicted target than to the other's;
3. fits the board plane in the first frame (the world's z = 0: it fixes the gauge's height
   and tilt), initialises the camera from the hand-eye solution of the first arm's views
   (:func:`autosurg.perception.handeye.calibrate_hand_eye`) and solves the joint calibration
   (:func:`autosurg.perception.arm_calibration.solve_joint_calibration`);
4. rejects it when :func:`~autosurg.perception.arm_calibration.plausibility_problems` finds
   a reason (raises :class:`CalibrationFailed`, a :class:`~.errors.RunFailure`), else sets
   ``camera.T_world_camera`` to the calibrated pose and returns the :class:`Calibration`,
   whose :meth:`Calibration.wrap` gives the corrected arms (:class:`~.arm_correction.CorrectedArm`);
5. sends the arms back to where they started.

Time (simulated, measured by ``benchmarks/calibration_accuracy.py``): about 6-8 s for 12
views of each arm. The expected accuracy is reported at :func:`task_check_joints`
(grasp-like poses over each arm's half and the hand-over holds).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from autosurg.perception.arm_calibration import (
    ArmView, BoardPlane, CalibrationRejected, JointCalibration, OffsetPrior, PlausibilityLimits, plausibility_problems,
    solve_joint_calibration,
)
from autosurg.perception.handeye import (
    MIN_POSES, SphereTarget, calibrate_hand_eye, camera_points, kabsch, target_centres, target_pose,
)
from autosurg.world import InputError, Pose
from autosurg.world.scenario import HANDOVER_POINT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .arm_correction import ArmCorrection, ArmKinematics, CorrectedArm
from .errors import RunFailure

#: Views wanted per arm (each with at least three spheres found).
VIEWS_PER_ARM = 12
#: Tool tips of the two arms at least this far apart at every view (m): the shafts converge
#: towards the centre, and each target must stay on its own side of the cloud.
MIN_TIP_SEPARATION = 0.045
#: Calibration region (world, m; distance from the centre line, y, tip height) and tilt (deg).
REGION_X, REGION_Y, REGION_Z, REGION_TILT = (0.015, 0.065), (-0.035, 0.035), (0.035, 0.06), (10.0, 35.0)
#: Settling: the measured tip, averaged over SETTLE_WINDOW readings (one per control cycle),
#: within these of the commanded pose and still (m, deg, m per 4 cycles); each widens to
#: three standard errors of the average when the readings are noisy.
SETTLE_POSITION, SETTLE_ANGLE_DEG, SETTLE_STILL = 2e-5, 0.02, 2e-6
SETTLE_WINDOW = 8
#: Readings averaged for a view (control cycles).
READINGS_AVERAGED = 8
#: Simulated-time budgets (s): to reach and settle at one pose, and for the whole calibration.
MOVE_BUDGET, TIME_BUDGET = 3.0, 30.0
#: A dropped frame is retried this many times, one control cycle apart.
FRAME_RETRIES = 20
#: Points farther than this from an arm's predicted target are not searched for its spheres (m).
TARGET_CROP = 0.05
#: Vertical tolerance the calibrated tip must meet at a grasp (m): a tool higher than
#: r sin(atan mu) = 0.77 mm over the tube's top misses it (README "Simulator", grasp tolerances).
GRASP_HEIGHT_TOLERANCE = 0.77e-3


class CalibrationFailed(RunFailure):
    """The calibration at start could not be made or was rejected (kind ``calibration``);
    ``result`` is the rejected solution when there was one."""

    def __init__(self, message: str, result: JointCalibration | None = None) -> None:
        super().__init__("calibration", message)
        self.result = result


# --------------------------------------------------------------------------- poses
def calibration_poses(kin: ArmKinematics, count: int, seed: int, *, region_x: tuple[float, float] = REGION_X,
                      region_y: tuple[float, float] = REGION_Y, region_z: tuple[float, float] = REGION_Z,
                      tilt_deg: tuple[float, float] = REGION_TILT, candidates: int = 300) -> list[np.ndarray]:
    """``count`` reachable, well-spread tool-tip poses ``T_world_tip`` (4, 4) over the arm's
    own half (the side of its remote centre), seeded by ``seed``.

    Candidates: tips uniform in the region (``region_x`` from the centre line), the tool
    pointing down tilted by ``tilt_deg`` about a random horizontal axis and rolled freely;
    those the nominal IK cannot reach are dropped; ``count`` are chosen by greedy
    farthest-point sampling in a combined metric (20 mm of position ~ 20 deg of rotation).
    """
    if count < 1:
        raise InputError(f"Expected a positive calibration pose count, got {count}.")
    rng = np.random.default_rng(seed)
    side = -1.0 if kin.T_world_rcm[0, 3] < 0 else 1.0
    down = Rotation.from_euler("x", 180.0, degrees=True)
    pool: list[np.ndarray] = []
    for _ in range(20 * candidates):  # draw budget
        if len(pool) == candidates:
            break
        axis = np.array([*rng.normal(size=2), 0.0])
        axis /= np.linalg.norm(axis)
        R = Rotation.from_rotvec(axis * np.radians(rng.uniform(*tilt_deg))) * down * Rotation.from_euler("z", rng.uniform(-np.pi, np.pi))
        T = np.eye(4)
        T[:3, :3] = R.as_matrix()
        T[:3, 3] = [side * rng.uniform(*region_x), rng.uniform(*region_y), rng.uniform(*region_z)]
        if kin.reachable(T):
            pool.append(T)
    if len(pool) < count:
        raise InputError(f"{kin.name}: only {len(pool)} reachable calibration poses found, {count} needed.")
    chosen = [0]
    dist = np.full(len(pool), np.inf)
    rots = Rotation.from_matrix(np.array([T[:3, :3] for T in pool]))
    pos = np.array([T[:3, 3] for T in pool])
    while len(chosen) < count:
        d = np.linalg.norm(pos - pos[chosen[-1]], axis=1) / 0.02 + np.degrees((rots[chosen[-1]].inv() * rots).magnitude()) / 20.0
        dist = np.minimum(dist, d)
        dist[chosen] = -1.0
        chosen.append(int(np.argmax(dist)))
    return [pool[i] for i in chosen]


def _pose_distance(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3]) / 0.02
                 + np.degrees(Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude()) / 20.0)


def visiting_order(poses: Sequence[np.ndarray], start: np.ndarray) -> list[np.ndarray]:
    """``poses`` in a short tour from ``start`` (nearest neighbour in the metric of
    :func:`calibration_poses`): shorter moves settle sooner."""
    left, out, here = list(poses), [], start
    while left:
        k = min(range(len(left)), key=lambda i: _pose_distance(here, left[i]))
        here = left.pop(k)
        out.append(here)
    return out


def pair_poses(first: list[np.ndarray], second: list[np.ndarray], min_separation: float = MIN_TIP_SEPARATION) -> list[tuple[np.ndarray, np.ndarray]]:
    """Pair the two arms' poses in order, taking for each of ``first`` the next of
    ``second`` whose tip is at least ``min_separation`` away (poses left unpaired are dropped)."""
    second = list(second)
    out = []
    for A in first:
        k = next((i for i, B in enumerate(second) if np.linalg.norm(A[:3, 3] - B[:3, 3]) >= min_separation), None)
        if k is not None:
            out.append((A, second.pop(k)))
    return out


def task_check_joints(kin: ArmKinematics) -> np.ndarray:
    """Joints (n, 6) of grasp-like poses where the expected accuracy is reported: the tool
    down at a flat ring's grasp height over the arm's half (10-90 mm from the centre line,
    y in +-50 mm, four jaw headings), the hand-over hold and receive, 10 mm above the peg tops."""
    side = -1.0 if kin.T_world_rcm[0, 3] < 0 else 1.0
    poses = []
    for heading in np.arange(4) * np.pi / 2:
        for y in (-0.05, 0.0, 0.05):
            for x in (0.01, 0.05, 0.09):
                poses.append(_tool_down([side * x, y, RING_TUBE_RADIUS], heading))
    c = np.asarray(HANDOVER_POINT, float)
    for a in (0.0, np.pi / 2, -np.pi / 2):
        p = c + RING_MAJOR_RADIUS * np.array([side * np.cos(a), np.sin(a), 0.0])
        poses.append(_tool_down(p, np.pi / 2 + a))
    out, seed = [], None
    for T in poses:
        try:
            seed = kin.inverse(np.linalg.inv(kin.T_world_rcm) @ T, seed)
        except InputError:
            continue
        out.append(seed)
    return np.array(out)


def _tool_down(p: Sequence[float], heading: float) -> np.ndarray:
    T = np.eye(4)
    x = np.array([np.cos(heading), np.sin(heading), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = p
    return T


# --------------------------------------------------------------------------- motion through the interfaces
def settle(arms: Mapping[str, Any], goals: Mapping[str, np.ndarray], clock: Any, budget: float = MOVE_BUDGET) -> dict[str, bool]:
    """Servo each arm of ``goals`` to its pose (4, 4) and let control cycles pass until every
    one's measured tip, averaged over :data:`SETTLE_WINDOW` readings, is at its commanded
    pose and still (tolerances in the module constants), at most ``budget`` s. Returns
    arm -> settled."""
    for a, T in goals.items():
        arms[a].servo_pose(Pose.from_matrix(T))
    readings: dict[str, list[np.ndarray]] = {a: [] for a in goals}
    prev: dict[str, np.ndarray | None] = {a: None for a in goals}
    done = {a: False for a in goals}
    t_end = clock.time + budget
    while clock.time < t_end and not all(done.values()):
        for _ in range(4):
            clock.step()
            for a in goals:
                readings[a].append(arms[a].measured_pose().as_matrix())
        for a, T in goals.items():
            if done[a]:
                continue
            win = readings[a] = readings[a][-SETTLE_WINDOW:]
            pos = np.array([R[:3, 3] for R in win])
            avg = pos.mean(axis=0)
            rotvec = np.degrees(Rotation.from_matrix(np.array([T[:3, :3].T @ R[:3, :3] for R in win])).as_rotvec())
            sem = float(np.linalg.norm(pos.std(axis=0))) / np.sqrt(len(pos))
            sem_ang = float(np.linalg.norm(rotvec.std(axis=0))) / np.sqrt(len(rotvec))
            still = prev[a] is not None and np.linalg.norm(avg - prev[a]) < max(SETTLE_STILL, 3 * sem)
            prev[a] = avg
            done[a] = bool(np.linalg.norm(avg - T[:3, 3]) < max(SETTLE_POSITION, 3 * sem)
                           and float(np.linalg.norm(rotvec.mean(axis=0))) < max(SETTLE_ANGLE_DEG, 3 * sem_ang) and still)
    return done


def average_joints(arms: Mapping[str, Any], names: Sequence[str], clock: Any, cycles: int = READINGS_AVERAGED) -> dict[str, np.ndarray]:
    """Each named arm's joint readings (6,) averaged over ``cycles`` control cycles (one
    reading is as noisy as the encoders)."""
    acc = {a: np.zeros(6) for a in names}
    for _ in range(cycles):
        clock.step()
        for a in names:
            acc[a] += arms[a].measured_joints()
    return {a: v / cycles for a, v in acc.items()}


def capture(camera: Any, clock: Any, retries: int = FRAME_RETRIES):
    """The next frame, retrying a dropped one up to ``retries`` times a cycle apart (or None)."""
    for _ in range(retries):
        frame = camera.capture()
        if frame is not None:
            return frame
        clock.step()
    return None


def split_by_target(points: np.ndarray, predicted: Mapping[str, np.ndarray], crop: float = TARGET_CROP) -> dict[str, np.ndarray]:
    """Point indices per arm: within ``crop`` of that arm's predicted target centre (3,),
    camera frame, and nearer to it than to any other arm's."""
    names = list(predicted)
    P = np.array([predicted[a] for a in names])
    d = np.linalg.norm(points[:, None, :] - P[None], axis=2)
    nearest = np.argmin(d, axis=1)
    return {a: np.flatnonzero((nearest == i) & (d[:, i] < crop)) for i, a in enumerate(names)}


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
    sim_time_s, wall_time_s, solve_s : simulated time of the motion and capture, wall time
        of the whole calibration, wall time of the solvers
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
        return {a: CorrectedArm(arm, self.corrections[a], self.kinematics[a]) if a in self.corrections else arm
                for a, arm in arms.items()}

    def describe(self) -> dict[str, Any]:
        """Plain data for the episode log and the report: what was measured (views, residuals,
        estimated offsets, expected accuracy) and what was changed (the camera pose, the
        corrections). Nothing here comes from ground truth."""
        s = self.solution
        D = s.T_world_camera @ np.linalg.inv(self.T_world_camera_before)
        arms = {}
        for a, c in s.arms.items():
            arms[a] = {
                "views": c.views, "spheres": c.spheres, "dropped_views": list(c.dropped),
                "residual_rms_mm": round(c.rms * 1e3, 4), "residual_max_mm": round(c.max_residual * 1e3, 4),
                "joint_offsets": _joint_dict(c.joint_offsets), "joint_offsets_sd": _joint_dict(c.joint_offsets_sd),
                "rcm_offset_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset],
                "rcm_offset_sd_mm": [round(float(v) * 1e3, 4) for v in c.rcm_offset_sd],
                "expected_tip_sd_mm": {"median": round(c.tip_sd[0] * 1e3, 4), "max": round(c.tip_sd[1] * 1e3, 4)},
                "expected_tip_sd_vertical_mm": {"median": round(c.tip_sd_vertical[0] * 1e3, 4), "max": round(c.tip_sd_vertical[1] * 1e3, 4)},
            }
        return {
            "measured": {
                "views": dict(self.views), "poses_visited": self.visited, "unsettled": self.unsettled,
                "board_plane": self.plane is not None, "hand_eye_rms_mm": round(self.hand_eye_rms * 1e3, 4),
                "residual_rms_mm": round(s.rms * 1e3, 4), "arms": arms,
                "camera_sd": {"rotation_deg": [round(float(np.degrees(v)), 5) for v in s.camera_sd[:3]],
                              "position_mm": [round(float(v) * 1e3, 4) for v in s.camera_sd[3:]]},
                "sim_time_s": round(self.sim_time_s, 3), "wall_time_s": round(self.wall_time_s, 3),
                "solve_s": round(self.solve_s, 3), "seed": self.seed,
            },
            "changed": {
                "camera_pose": {"T_world_camera": np.round(s.T_world_camera, 6).tolist(),
                                "moved_mm": round(float(np.linalg.norm(D[:3, 3])) * 1e3, 3),
                                "turned_deg": round(float(np.degrees(Rotation.from_matrix(D[:3, :3]).magnitude())), 4)},
                "corrections": sorted(self.corrections),
                "note": "perception uses the calibrated camera pose; the listed arms are commanded and read through "
                        "their kinematic correction (joint offsets and remote-centre offset above)",
            },
        }


def _joint_dict(v: np.ndarray) -> dict[str, float]:
    from autosurg.perception.arm_calibration import JOINT_LABELS

    return {(f"{n}_mm" if i == 2 else f"{n}_deg"): round(float(v[i] * 1e3 if i == 2 else np.degrees(v[i])), 5)
            for i, n in enumerate(JOINT_LABELS)}


def _predicted_target(kin: ArmKinematics, q: np.ndarray, X: np.ndarray, centroid_tool: np.ndarray) -> np.ndarray:
    T = kin.nominal_tip(q)
    p = T[:3, :3] @ centroid_tool + T[:3, 3]
    return X[:3, :3].T @ (p - X[:3, 3])


def board_plane(points_camera: np.ndarray, X: np.ndarray, seed: int) -> BoardPlane | None:
    """The board's plane (camera frame) in a camera-frame cloud (N, 3), searched among the
    points that the camera pose ``X`` (4, 4) puts over the board's inner part within 15 mm
    of z = 0 (RANSAC, then SVD on its inliers), or None."""
    from autosurg.perception.scene import fit_base_plane

    world = points_camera @ X[:3, :3].T + X[:3, 3]
    sel = (np.abs(world[:, 0]) < 0.07) & (np.abs(world[:, 1]) < 0.045) & (np.abs(world[:, 2]) < 0.015)
    pts = points_camera[sel]
    if len(pts) > 20000:
        pts = pts[np.random.default_rng(seed).choice(len(pts), 20000, replace=False)]
    plane = fit_base_plane(pts, seed=seed, up=X[:3, :3].T @ np.array([0.0, 0.0, 1.0]), max_tilt_deg=10.0, min_support=0.5)
    return None if plane is None else BoardPlane(plane.normal, plane.offset)


def _initial_camera(views: list[ArmView], kinematics: Mapping[str, ArmKinematics], target: SphereTarget,
                    Y: np.ndarray) -> tuple[np.ndarray, float]:
    """The camera from the hand-eye solution of the first arm's views (its believed frame),
    or, with fewer than :data:`MIN_POSES` views or an unobservable set, the absolute
    orientation (Kabsch) of every sphere against the nominal model; with its residual RMS (m)."""
    model = target.model()
    first = views[0].arm
    mine = [v for v in views if v.arm == first]
    A = [kinematics[first].nominal_tip(v.joints) for v in mine]
    B = [target_pose(dict(v.centres), target) for v in mine]
    try:
        res = calibrate_hand_eye(A, B, [dict(v.centres) for v in mine], target=target)
        return res.T_world_camera, res.rms
    except InputError:
        src, dst = [], []
        for v in views:
            T = kinematics[v.arm].nominal_tip(v.joints) @ Y
            for c, m in v.centres.items():
                src.append(m)
                dst.append(T[:3, :3] @ model[c] + T[:3, 3])
        X = kabsch(np.array(src), np.array(dst))
        r = np.array(src) @ X[:3, :3].T + X[:3, 3] - np.array(dst)
        return X, float(np.sqrt(np.mean(r ** 2)))


def calibrate_at_start(arms: Mapping[str, Any], camera: Any, clock: Any, kinematics: Mapping[str, ArmKinematics], *,
                       target: SphereTarget, T_tool_target: np.ndarray | None = None, seed: int = 0, log: Any = None,
                       views_per_arm: int = VIEWS_PER_ARM, time_budget: float = TIME_BUDGET,
                       prior: OffsetPrior | None = None, limits: PlausibilityLimits | None = None,
                       return_to_start: bool = True) -> Calibration:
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
    views_per_arm : views wanted per arm (>= 10, the hand-eye's minimum)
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
        raise InputError(f"Expected a kinematic model for each arm to calibrate, all among the arms {sorted(arms)}, got {names}.")
    if views_per_arm < MIN_POSES:
        raise InputError(f"Expected at least {MIN_POSES} views per arm, got {views_per_arm}.")
    Y = np.eye(4) if T_tool_target is None else np.asarray(T_tool_target, float)
    centroid_tool = Y[:3, :3] @ np.mean(list(target.model().values()), axis=0) + Y[:3, 3]
    X_before = np.array(camera.T_world_camera, float)
    t0 = clock.time
    starts = {a: arms[a].measured_pose().as_matrix() for a in names}
    spare = views_per_arm + views_per_arm // 2 + 2
    tours = {a: visiting_order(calibration_poses(kinematics[a], spare, seed + 17 * i), starts[a]) for i, a in enumerate(names)}
    plan = pair_poses(tours[names[0]], tours[names[1]]) if len(names) == 2 else [(T,) for T in tours[names[0]]]
    views: list[ArmView] = []
    count = {a: 0 for a in names}
    visited = unsettled = 0
    plane: BoardPlane | None = None
    for goals in plan:
        if all(count[a] >= views_per_arm for a in names) or clock.time - t0 > time_budget:
            break
        done = settle(arms, dict(zip(names, goals)), clock)
        visited += 1
        unsettled += sum(not ok for ok in done.values())
        frame = capture(camera, clock)
        q = average_joints(arms, names, clock)
        if frame is None:
            continue
        pts, cols = camera_points(frame, camera.intrinsics)
        if plane is None:
            plane = board_plane(pts, X_before, seed)
        parts = split_by_target(pts, {a: _predicted_target(kinematics[a], q[a], X_before, centroid_tool) for a in names})
        for a, idx in parts.items():
            centres = target_centres(pts[idx], cols[idx], target=target)
            if len(centres) >= 3 and count[a] < views_per_arm:
                views.append(ArmView(a, q[a], centres))
                count[a] += 1
    sim_time = clock.time - t0
    short = [a for a in names if count[a] < views_per_arm]
    if short:
        raise CalibrationFailed(f"the calibration saw the target of {', '.join(short)} in only "
                                f"{', '.join(str(count[a]) for a in short)} views of {visited} within {sim_time:.1f} s; "
                                f"{views_per_arm} are needed.")
    t1 = time.perf_counter()
    X0, he_rms = _initial_camera(views, kinematics, target, Y)
    checks = {a: task_check_joints(kinematics[a]) for a in names}
    models = {a: kinematics[a].model() for a in names}
    limits = limits or PlausibilityLimits(max_tip_sd_vertical=GRASP_HEIGHT_TOLERANCE / 3)
    try:
        sol = solve_joint_calibration(views, models, target, X0, T_tool_target=Y, prior=prior, plane=plane,
                                      check_joints=checks)
    except CalibrationRejected as exc:
        raise CalibrationFailed(f"calibration rejected: {exc}", exc.result) from None
    solve_s = time.perf_counter() - t1
    problems = plausibility_problems(sol, prior, limits)
    corrections = {a: ArmCorrection(a, c.joint_offsets.copy(), c.T_world_rcm.copy()) for a, c in sol.arms.items()}
    cal = Calibration(sol, corrections, {a: kinematics[a] for a in names}, X_before, dict(count), visited, unsettled, plane,
                      X0, he_rms, sim_time, 0.0, solve_s, seed, views)
    if problems:
        if log is not None:
            log.write("calibration", clock.time, accepted=False, reason=problems[0], **cal.describe()["measured"])
        raise CalibrationFailed(f"calibration rejected: {problems[0]}", sol)
    camera.T_world_camera = sol.T_world_camera.copy()
    if return_to_start:
        settle(arms, starts, clock)
    cal.wall_time_s = time.perf_counter() - wall0
    if log is not None:
        log.write("calibration", clock.time, accepted=True, **cal.describe())
    return cal


__all__ = [
    "Calibration", "CalibrationFailed", "GRASP_HEIGHT_TOLERANCE", "MIN_TIP_SEPARATION", "VIEWS_PER_ARM", "average_joints",
    "board_plane", "calibrate_at_start", "calibration_poses", "capture", "pair_poses", "settle", "split_by_target",
    "task_check_joints", "visiting_order",
]

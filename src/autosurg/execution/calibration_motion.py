"""Where the arms go during the calibration at start, and how they get there, through the
interfaces only (:mod:`.calibration` drives it).

* :func:`calibration_poses`: a fixed set of reachable, well-spread poses (the hand-eye
  calibration of :mod:`autosurg.bench.handeye_sim` uses it);
* :class:`PoseChooser`: the calibration at start's poses, chosen one at a time per arm:
  among random candidates over the arm's own half (:data:`REGION_X` from the centre line,
  15 mm across it too, where the other arm is not,
  :data:`REGION_Y`, tips :data:`REGION_Z` above the board: at least 5 mm above the peg
  tops, 25 mm above the rings; the tool tilted :data:`REGION_TILT` about a random horizontal axis, the
  jaw hinge within :data:`HEADING_RANGE` of the home heading), those whose target the camera sees with a margin under its current pose
  estimate, farthest from the poses already visited, reachable by the nominal IK, at least
  :data:`MIN_TIP_SEPARATION` from the other arm's tip. The first pose of each arm is the
  one whose target is most central in the nominal view (the camera may be 10-40 mm off
  before any view); after the first view the camera estimate is good to the arms' few
  millimetres of error and the margin narrows;
* :func:`move`, :func:`settle`, :func:`approach`, :func:`average_joints`, :func:`capture`:
  move along straight lines, servo and wait, end a motion in a known direction, through a
  clock.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from autosurg.interfaces import DepthCamera, RGBDFrame
from autosurg.world import InputError, Pose
from autosurg.world.scene import HANDOVER_POINT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .arm_correction import ArmKinematics

#: Tool tips of the two arms at least this far apart at every view (m): the shafts converge
#: towards the centre, and each target must stay on its own side of the cloud.
MIN_TIP_SEPARATION = 0.045
#: Two arms moving between views whose tips would pass closer than this move one at a time
#: (m): twice the monitor's unsafe distance (5 mm), for the arms' tip errors before calibration.
SAFE_PASSING = 0.010
#: Candidate region (world, m; distance from the centre line, y, tip height) and tilt (deg).
REGION_X, REGION_Y, REGION_Z, REGION_TILT = (-0.015, 0.075), (-0.06, 0.04), (0.03, 0.06), (10.0, 35.0)
#: The jaw hinge turns at most this far (rad) either side of the arm's home heading (the
#: instrument roll then moves less between poses: a full turn takes 1.6 s at 4 rad/s).
HEADING_RANGE = np.pi / 2
#: Random candidate poses per arm.
CANDIDATES = 600
#: Image margin (px) a target's spheres keep from the border: with the nominal camera pose
#: (known to 10-40 mm: 40-170 px at 0.14 m) and once a view has placed the camera to the
#: arms' few millimetres (30 px ~ 7 mm at 0.14 m).
MARGIN_NOMINAL_PX, MARGIN_KNOWN_PX = 60.0, 30.0
#: Nearest depth a sphere may have (m): the D435 with the close-range disparity shift of
#: the simulator's profiles returns from 0.115 m; 3 mm more for the camera estimate's error.
MIN_TARGET_DEPTH = 0.118
#: Candidates whose travel is weighed (the farthest in view), and the weight of a move's
#: travel time in the choice (1 s counts like 60 mm of spread).
SHORTLIST, TRAVEL_WEIGHT = 8, 3.0
#: Settling: the measured tip, averaged over SETTLE_WINDOW readings (one per control cycle),
#: within these of the commanded pose and still (m, deg, m per 4 cycles); each widens to
#: three standard errors of the average when the readings are noisy.
SETTLE_POSITION, SETTLE_ANGLE_DEG, SETTLE_STILL = 2e-5, 0.02, 2e-6
SETTLE_WINDOW = 8
#: Joint settling tolerance (rad, m): a reading within it of the command and still.
SETTLE_JOINTS = np.array(
    [np.radians(0.005), np.radians(0.005), 5e-6, np.radians(0.01), np.radians(0.01), np.radians(0.01)]
)
#: The last step of each played joint before a view (rad, rad, m): more than twice the
#: largest play a PSM's cables are given here (0.2 deg, 0.3 mm), a tip motion under a millimetre.
APPROACH_STEP = np.array([np.radians(0.4), np.radians(0.4), 0.0004, 0.0, 0.0, 0.0])
#: Control cycles the first step of :func:`approach` is held (the motors cover 0.4 deg in one).
APPROACH_DWELL = 3
#: Readings averaged for a view (control cycles).
READINGS_AVERAGED = 8
#: Tool-tip speeds of a move (m/s vertically and horizontally, rad/s): within the simulated
#: PSM's set-point limits (insertion 0.1 m/s, mostly vertical motion; outer joints 2 rad/s at
#: a lever of 0.08 m or more, horizontal motion; wrist 4 rad/s).
LINEAR_SPEED, LATERAL_SPEED, ANGULAR_SPEED = 0.09, 0.15, 3.0
#: Simulated-time budget (s) to settle at a pose once the move has ended.
MOVE_BUDGET = 1.5
#: A dropped frame is retried this many times, one control cycle apart.
FRAME_RETRIES = 20


# --------------------------------------------------------------------------- poses
def calibration_poses(
    kin: ArmKinematics,
    count: int,
    seed: int,
    *,
    region_x: tuple[float, float] = (0.015, 0.065),
    region_y: tuple[float, float] = (-0.035, 0.035),
    region_z: tuple[float, float] = REGION_Z,
    tilt_deg: tuple[float, float] = REGION_TILT,
    candidates: int = 300,
) -> list[np.ndarray]:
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
        R = (
            Rotation.from_rotvec(axis * np.radians(rng.uniform(*tilt_deg)))
            * down
            * Rotation.from_euler("z", rng.uniform(-np.pi, np.pi))
        )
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
        d = (
            np.linalg.norm(pos - pos[chosen[-1]], axis=1) / 0.02
            + np.degrees((rots[chosen[-1]].inv() * rots).magnitude()) / 20.0
        )
        dist = np.minimum(dist, d)
        dist[chosen] = -1.0
        chosen.append(int(np.argmax(dist)))
    return [pool[i] for i in chosen]


def _pose_distance(A: np.ndarray, B: np.ndarray) -> float:
    return float(
        np.linalg.norm(A[:3, 3] - B[:3, 3]) / 0.02
        + np.degrees(Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude()) / 20.0
    )


def candidate_poses(
    kin: ArmKinematics,
    count: int,
    rng: np.random.Generator,
    *,
    region_x: tuple[float, float] = REGION_X,
    region_y: tuple[float, float] = REGION_Y,
    region_z: tuple[float, float] = REGION_Z,
    tilt_deg: tuple[float, float] = REGION_TILT,
) -> np.ndarray:
    """``count`` random tool-tip poses ``T_world_tip`` (count, 4, 4) over the arm's own half
    (see the module docstring); not checked for reach."""
    side = -1.0 if kin.T_world_rcm[0, 3] < 0 else 1.0
    axes = np.column_stack([rng.normal(size=(count, 2)), np.zeros(count)])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    tilt = np.radians(rng.uniform(*tilt_deg, count))
    R = (
        Rotation.from_rotvec(axes * tilt[:, None])
        * Rotation.from_euler("x", 180.0, degrees=True)
        * Rotation.from_euler("z", side * np.pi / 2 + rng.uniform(-HEADING_RANGE, HEADING_RANGE, count)[:, None])
    )
    T = np.tile(np.eye(4), (count, 1, 1))
    T[:, :3, :3] = R.as_matrix()
    T[:, :3, 3] = np.column_stack(
        [side * rng.uniform(*region_x, count), rng.uniform(*region_y, count), rng.uniform(*region_z, count)]
    )
    return T


def target_margin(T: np.ndarray, X: np.ndarray, intrinsics: Any, points_tool: np.ndarray) -> np.ndarray:
    """Smallest distance (px) of any sphere of each pose's target to the image border (negative:
    outside; -inf: nearer than :data:`MIN_TARGET_DEPTH`), for poses ``T`` (n, 4, 4) seen by a
    camera at ``X`` (4, 4); ``points_tool`` (k, 3) the spheres in the tool-tip frame."""
    world = np.einsum("nij,kj->nki", T[:, :3, :3], points_tool) + T[:, None, :3, 3]
    cam = (world - X[:3, 3]) @ X[:3, :3]
    z = cam[..., 2]
    u = intrinsics.fx * cam[..., 0] / z + intrinsics.cx
    v = intrinsics.fy * cam[..., 1] / z + intrinsics.cy
    m = np.minimum(np.minimum(u, intrinsics.width - u), np.minimum(v, intrinsics.height - v))
    m = np.where(z < MIN_TARGET_DEPTH, -np.inf, m)
    return m.min(axis=1)


class PoseChooser:
    """One arm's calibration poses, chosen one at a time (see the module docstring).

    Parameters
    ----------
    kin : the arm's nominal kinematics
    points_tool : (k, 3) the target's spheres in the tool-tip frame
    intrinsics : the camera's
    seed : seeds the candidates
    """

    def __init__(
        self, kin: ArmKinematics, points_tool: np.ndarray, intrinsics: Any, seed: int, candidates: int = CANDIDATES
    ) -> None:
        self.kin, self.points, self.intrinsics = kin, np.asarray(points_tool, float), intrinsics
        self.pool = candidate_poses(kin, candidates, np.random.default_rng(seed))
        self._rot = Rotation.from_matrix(self.pool[:, :3, :3])
        self.left = np.ones(len(self.pool), bool)
        self.visited: list[int] = []

    def _spread(self) -> np.ndarray:
        """Each candidate's distance to the nearest visited pose (20 mm ~ 20 deg)."""
        d = np.full(len(self.pool), np.inf)
        for i in self.visited:
            dp = np.linalg.norm(self.pool[:, :3, 3] - self.pool[i, :3, 3], axis=1) / 0.02
            dr = np.degrees((self._rot[i].inv() * self._rot).magnitude()) / 20.0
            d = np.minimum(d, dp + dr)
        return d

    def next(
        self,
        X: np.ndarray,
        margin_px: float,
        q_now: np.ndarray,
        avoid: Sequence[np.ndarray] = (),
        min_separation: float = MIN_TIP_SEPARATION,
    ) -> np.ndarray | None:
        """The next pose ``T_world_tip`` (4, 4) for a camera believed at ``X`` (4, 4), the arm
        at joints ``q_now`` (6,), its tip at least ``min_separation`` from each of the points
        ``avoid`` (3,); None when no candidate is left.

        Among the :data:`SHORTLIST` reachable candidates in view that are farthest from the
        visited poses (the most central in view for the first), the one with the best spread
        less :data:`TRAVEL_WEIGHT` times its travel time (:func:`move_time` from the pose of
        ``q_now``).
        """
        margin = target_margin(self.pool, X, self.intrinsics, self.points)
        ok = self.left & (margin >= margin_px)
        for p in avoid:
            ok &= np.linalg.norm(self.pool[:, :3, 3] - p, axis=1) >= min_separation
        score = self._spread() if self.visited else margin / 20.0  # 20 px of margin ~ one unit
        T_rcm_inv = np.linalg.inv(self.kin.T_world_rcm)
        here = self.kin.nominal_tip(q_now)
        shortlist: list[tuple[float, int]] = []
        for i in np.argsort(-np.where(ok, score, -np.inf)):
            if not ok[i] or len(shortlist) == SHORTLIST:
                break
            try:
                self.kin.inverse(T_rcm_inv @ self.pool[i], q_now)
            except InputError:
                self.left[i] = False
                continue
            shortlist.append((float(score[i]) - TRAVEL_WEIGHT * move_time(here, self.pool[i]), int(i)))
        if not shortlist:
            return None
        i = max(shortlist)[1]
        self.left[i] = False
        self.visited.append(i)
        return self.pool[i].copy()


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


def _tool_down(p: Sequence[float] | np.ndarray, heading: float) -> np.ndarray:
    T = np.eye(4)
    x = np.array([np.cos(heading), np.sin(heading), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = p
    return T


# --------------------------------------------------------------------------- motion through the interfaces
def interpolated_poses(A: np.ndarray, B: np.ndarray, n: int) -> list[np.ndarray]:
    """``n`` poses (4, 4) from ``A`` (excluded) to ``B`` (included): positions on the straight
    line, orientations by slerp."""
    from scipy.spatial.transform import Slerp

    slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.array([A[:3, :3], B[:3, :3]])))
    steps = np.arange(1, n + 1) / n
    R = slerp(steps).as_matrix()  # one call for the whole path: SciPy's per-call cost was 0.3 ms
    out = []
    for k, s in enumerate(steps):
        T = np.eye(4)
        T[:3, :3] = R[k]
        T[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
        out.append(T)
    return out


def move_time(A: np.ndarray, B: np.ndarray) -> float:
    """Duration (s) of a :func:`move` from pose ``A`` to ``B`` (4, 4)."""
    turn = Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude()
    d = B[:3, 3] - A[:3, 3]
    return max(
        abs(float(d[2])) / LINEAR_SPEED, float(np.linalg.norm(d[:2])) / LATERAL_SPEED, float(turn) / ANGULAR_SPEED
    )


def _closest_passing(path: list[np.ndarray], other: list[np.ndarray]) -> float:
    """Smallest distance (m) between the tips of two paths of poses (4, 4) walked together
    (``other`` of one pose: an arm standing still)."""
    p = np.array([T[:3, 3] for T in path])
    q = np.array([T[:3, 3] for T in other])
    if len(q) == 1:
        return float(np.min(np.linalg.norm(p - q[0], axis=1)))
    n = min(len(p), len(q))
    return float(np.min(np.linalg.norm(p[:n] - q[:n], axis=1)))


def move(arms: Mapping[str, Any], goals: Mapping[str, np.ndarray], clock: Any) -> None:
    """Move each arm of ``goals`` to its pose (4, 4) along the straight line from where it
    measures itself, within :data:`LINEAR_SPEED`, :data:`LATERAL_SPEED` and
    :data:`ANGULAR_SPEED` (:func:`move_time`), one servo
    command per control cycle, all arms arriving together. A servoed joint-space move would
    swing the tip below both ends (the outer joints finish before the insertion) and into the
    pegs; on the line the tip never goes lower than the lower end.

    Two arms whose lines, walked together, would bring their tips within
    :data:`SAFE_PASSING` of each other move one after the other instead, in the order that
    keeps the moving tip farthest from the standing one (the views keep
    :data:`MIN_TIP_SEPARATION`, the lines between them may cross)."""
    starts = {a: arms[a].measured_pose().as_matrix() for a in goals}
    if len(goals) == 2:
        a, b = list(goals)
        n = max(2, int(np.ceil(max(move_time(starts[x], goals[x]) for x in (a, b)) / clock.dt)))
        together = _closest_passing(
            interpolated_poses(starts[a], goals[a], n), interpolated_poses(starts[b], goals[b], n)
        )
        if together < SAFE_PASSING:

            def passing(first: str, second: str) -> float:
                m1 = _closest_passing(interpolated_poses(starts[first], goals[first], n), [starts[second]])
                m2 = _closest_passing(interpolated_poses(starts[second], goals[second], n), [goals[first]])
                return min(m1, m2)

            first, second = max([(a, b), (b, a)], key=lambda order: passing(*order))
            _move_together(arms, {first: goals[first]}, clock)
            _move_together(arms, {second: goals[second]}, clock)
            return
    _move_together(arms, goals, clock)


def _move_together(arms: Mapping[str, Any], goals: Mapping[str, np.ndarray], clock: Any) -> None:
    starts = {a: arms[a].measured_pose().as_matrix() for a in goals}
    duration = max(move_time(starts[a], T) for a, T in goals.items())
    n = max(1, int(np.ceil(duration / clock.dt)))
    paths = {a: interpolated_poses(starts[a], T, n) for a, T in goals.items()}
    for k in range(n):
        for a in goals:
            try:
                arms[a].servo_pose(Pose.from_matrix(paths[a][k]))
            except InputError:
                continue  # a waypoint out of reach: the next one (the goal is reachable)
        clock.step()


def _standard_error(x: np.ndarray) -> float:
    """Standard error (norm over the columns) of the mean of readings ``x`` (n, k) whose noise
    is independent from one reading to the next, taken from successive differences so that
    a motion still under way does not pass for noise (and widen the tolerances with it)."""
    return float(np.linalg.norm(np.std(np.diff(x, axis=0), axis=0) / np.sqrt(2.0))) / np.sqrt(len(x))


def settle(
    arms: Mapping[str, Any], goals: Mapping[str, np.ndarray], clock: Any, budget: float = MOVE_BUDGET
) -> dict[str, bool]:
    """Move each arm of ``goals`` to its pose (4, 4) (:func:`move`) and let control cycles pass
    until every one's measured tip, averaged over :data:`SETTLE_WINDOW` readings, is at its
    commanded pose and still (tolerances in the module constants), at most ``budget`` s after
    the move. Returns arm -> settled."""
    move(arms, goals, clock)
    for a, T in goals.items():
        arms[a].servo_pose(Pose.from_matrix(T))

    def at_goal(a: str, win: list[np.ndarray], prev: np.ndarray | None) -> tuple[bool, np.ndarray]:
        T = goals[a]
        pos = np.array([R[:3, 3] for R in win])
        avg = pos.mean(axis=0)
        rotvec = np.degrees(Rotation.from_matrix(np.array([T[:3, :3].T @ R[:3, :3] for R in win])).as_rotvec())
        sem, sem_ang = _standard_error(pos), _standard_error(rotvec)
        still = prev is not None and np.linalg.norm(avg - prev) < max(SETTLE_STILL, 3 * sem)
        done = bool(
            np.linalg.norm(avg - T[:3, 3]) < max(SETTLE_POSITION, 3 * sem)
            and float(np.linalg.norm(rotvec.mean(axis=0))) < max(SETTLE_ANGLE_DEG, 3 * sem_ang)
            and still
        )
        return done, avg

    done, _, _ = _wait_settled(list(goals), clock, budget, lambda a: arms[a].measured_pose().as_matrix(), at_goal)
    return done


def _wait_settled(
    names: list[str],
    clock: Any,
    budget: float,
    read: Callable[[str], np.ndarray],
    at_goal: Callable[[str, list[np.ndarray], np.ndarray | None], tuple[bool, np.ndarray]],
) -> tuple[dict[str, bool], dict[str, np.ndarray | None], dict[str, list[np.ndarray]]]:
    """Let control cycles pass, four at a time with a ``read(arm)`` of each arm every cycle,
    until ``at_goal(arm, last SETTLE_WINDOW readings, the previous window's average or None)``
    says every arm settled, at most ``budget`` s; ``at_goal`` returns (settled, this window's
    average). Returns (arm -> settled, arm -> its last window's average (None: no full window
    yet), arm -> its last readings)."""
    readings: dict[str, list[np.ndarray]] = {a: [] for a in names}
    prev: dict[str, np.ndarray | None] = {a: None for a in names}
    done = {a: False for a in names}
    t_end = clock.time + budget
    while clock.time < t_end and not all(done.values()):
        for _ in range(4):
            clock.step()
            for a in names:
                readings[a].append(read(a))
        for a in names:
            if done[a]:
                continue
            win = readings[a] = readings[a][-SETTLE_WINDOW:]
            if len(win) < SETTLE_WINDOW:
                continue
            done[a], prev[a] = at_goal(a, win, prev[a])
    return done, prev, readings


def approach(
    arms: Mapping[str, Any], directions: Mapping[str, np.ndarray], clock: Any, budget: float = MOVE_BUDGET
) -> tuple[dict[str, bool], dict[str, np.ndarray]]:
    """End each arm's motion on its played joints in a known direction: from where it is
    (its readings ``c``, the end of a move), command ``c - direction * APPROACH_STEP`` for
    :data:`APPROACH_DWELL` cycles, then ``c`` again and wait until the readings are still
    there (:func:`settle_joints`); every played joint has then last moved by more than twice
    its play in ``directions[arm]`` (6,) (+1, -1), so the play sits on a known side (the
    calibration tells it from the offsets when the signs vary). Needs ``servo_joints``.
    Returns (arm -> settled, arm -> the readings (6,) averaged over the last still window)."""
    q0 = average_joints(arms, list(directions), clock, 2)
    for a, d in directions.items():
        arms[a].servo_joints(q0[a] - np.sign(d) * APPROACH_STEP)
    for _ in range(APPROACH_DWELL):  # the play follows the command side, which moves at once
        clock.step()
    for a in directions:
        arms[a].servo_joints(q0[a])
    return settle_joints(arms, q0, clock, budget)


def settle_joints(
    arms: Mapping[str, Any], goals: Mapping[str, np.ndarray], clock: Any, budget: float = MOVE_BUDGET
) -> tuple[dict[str, bool], dict[str, np.ndarray]]:
    """Let control cycles pass until each arm's joint readings, averaged over
    :data:`SETTLE_WINDOW` cycles, are within :data:`SETTLE_JOINTS` (or three standard errors)
    of ``goals[arm]`` (6,) and still, at most ``budget`` s. Returns (arm -> settled, arm ->
    the last window's average (6,): a still arm's readings with the noise averaged down)."""

    def at_goal(a: str, win: list[np.ndarray], prev: np.ndarray | None) -> tuple[bool, np.ndarray]:
        avg = np.mean(win, axis=0)
        tol = np.maximum(SETTLE_JOINTS, 3 * np.std(np.diff(win, axis=0), axis=0) / np.sqrt(2.0 * len(win)))
        done = bool(prev is not None and np.all(np.abs(avg - goals[a]) < tol) and np.all(np.abs(avg - prev) < tol))
        return done, avg

    done, avg_of, readings = _wait_settled(
        list(goals), clock, budget, lambda a: np.asarray(arms[a].measured_joints(), float), at_goal
    )
    return done, {a: avg if (avg := avg_of[a]) is not None else np.mean(readings[a], axis=0) for a in goals}


def average_joints(
    arms: Mapping[str, Any], names: Sequence[str], clock: Any, cycles: int = READINGS_AVERAGED
) -> dict[str, np.ndarray]:
    """Each named arm's joint readings (6,) averaged over ``cycles`` control cycles (one
    reading is as noisy as the encoders)."""
    acc = {a: np.zeros(6) for a in names}
    for _ in range(cycles):
        clock.step()
        for a in names:
            acc[a] += arms[a].measured_joints()
    return {a: v / cycles for a, v in acc.items()}


def capture(camera: DepthCamera, clock: Any, retries: int = FRAME_RETRIES) -> RGBDFrame | None:
    """The next frame, retrying a dropped one up to ``retries`` times a cycle apart (or None)."""
    for _ in range(retries):
        frame = camera.capture()
        if frame is not None:
            return frame
        clock.step()
    return None


__all__ = [
    "CANDIDATES",
    "MIN_TIP_SEPARATION",
    "PoseChooser",
    "average_joints",
    "calibration_poses",
    "candidate_poses",
    "capture",
    "approach",
    "interpolated_poses",
    "move",
    "move_time",
    "settle",
    "settle_joints",
    "target_margin",
    "task_check_joints",
]

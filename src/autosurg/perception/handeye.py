"""Hand-eye calibration of the fixed camera against a target carried by a PSM.

Set-up (eye-to-hand): the camera is fixed relative to the world; a rigid target is held by
a PSM's tool. At pose ``i`` the arm's kinematics give ``T_world_tool[i]`` and the camera
measures the target, so with the unknowns ``X = T_world_camera`` and ``Y = T_tool_target``

    T_world_tool[i] @ Y = X @ T_camera_target[i]          (the AX = ZB form)

for every pose. We solve it in two steps: OpenCV's ``cv2.calibrateHandEye`` (Park and
Martin 1994, in its eye-to-hand use: pass the inverses of the tool poses and it returns
the camera-to-base transform) gives an initial ``X``, ``Y`` follows in closed form, then a
least-squares refinement (scipy, rotation vectors) of both over the measured target
points themselves minimises ``|T_world_tool[i] Y s_j - X m_ij|`` in metres, which weights
the evidence as the sensor provides it.

The target is a marker of four spheres of distinct colours at known, non-coplanar positions
in the target frame (:class:`SphereTarget`; :data:`DEFAULT_TARGET` unless the caller passes
the layout of its own target): each sphere is found by colour in the camera-frame cloud and
its centre by a known-radius sphere fit, so correspondences need no matching and spheres
look the same from every side. Other objects of the same colours (rings, pegs) are told
apart by shape -- a cluster must be no wider than the sphere and fit it to a fraction of its
radius -- and by the target's own geometry: the chosen centres must match the model's
pairwise distances (a sphere whose centre does not is dropped).

:func:`calibrate_from_views` is the whole procedure on raw data: pairs of (measured tool
pose, RGB-D frame) and the camera intrinsics in, ``T_world_camera`` out. It never uses a
camera pose (that is the unknown), so any driver -- the simulator's, a real arm's -- feeds it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import product

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from autosurg.interfaces import CameraIntrinsics, RGBDFrame
from autosurg.world import InputError, Pose

from .cloud import euclidean_clusters
from .colour import ColourThresholds, classify_colours, saturated_mask

#: Target spheres: colour class -> centre in the target frame (m). Our own design.
TARGET_SPHERES: dict[str, tuple[float, float, float]] = {
    "red": (0.012, 0.0, 0.0),
    "green": (-0.006, 0.010, 0.0),
    "blue": (-0.006, -0.010, 0.0),
    "yellow": (0.0, 0.002, 0.012),
}
TARGET_SPHERE_RADIUS = 0.0025
MIN_POSES = 10
#: A detected sphere set must match the model's pairwise centre distances to this (m).
MAX_LAYOUT_RESIDUAL = 0.001


@dataclass(frozen=True)
class SphereTarget:
    """A calibration target: sphere colour class -> centre (3,) in the target frame (m), and
    the common sphere radius (m). Colours are those of :data:`autosurg.world.RING_COLOURS`
    (the colour classes of :mod:`.colour`)."""

    spheres: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(TARGET_SPHERES))
    radius: float = TARGET_SPHERE_RADIUS

    def __post_init__(self) -> None:
        from autosurg.world import RING_COLOURS

        bad = [c for c in self.spheres if c not in RING_COLOURS]
        if bad:
            raise InputError(f"Expected target sphere colours among {RING_COLOURS}, got {bad}.")
        if len(self.spheres) < 3:
            raise InputError(f"A sphere target needs at least 3 spheres, got {len(self.spheres)}.")
        if not 0.0 < self.radius < 0.05:
            raise InputError(f"Expected a sphere radius in (0, 0.05) m, got {self.radius}.")
        pts = np.array(list(self.spheres.values()), dtype=float)
        if np.linalg.matrix_rank(pts[1:] - pts[0], tol=1e-4) < 2:
            raise InputError("The target's sphere centres must not be collinear.")

    def model(self) -> dict[str, np.ndarray]:
        """Sphere centres as arrays, target frame."""
        return {c: np.asarray(p, dtype=float) for c, p in self.spheres.items()}


DEFAULT_TARGET = SphereTarget()


@dataclass(frozen=True)
class HandEyeResult:
    """Calibration outcome.

    Attributes
    ----------
    T_world_camera : (4, 4) camera pose in the world frame
    T_tool_target : (4, 4) target pose in the tool frame
    rms : float, metres, RMS of the refined point residuals
    poses : int, poses used
    rejected : int, views left out (target not seen with >= 3 spheres, or dropped frame)
    spheres : int, sphere centres used in the refinement
    """

    T_world_camera: np.ndarray
    T_tool_target: np.ndarray
    rms: float
    poses: int
    rejected: int = 0
    spheres: int = 0


def _transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def kabsch(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rigid transform (4, 4) minimising ``|T src - dst|`` over corresponding points (K, 3) (Kabsch 1976)."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    U, _, Vt = np.linalg.svd((src - cs).T @ (dst - cd))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return _transform(R, cd - R @ cs)


def fit_sphere(points: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """Centre (3,) of a sphere of known ``radius`` through ``points`` (N, 3), and the RMS residual (m).

    Linear algebraic fit first (|p|^2 = 2 p.c + k), then Gauss-Newton with the radius fixed.
    """
    A = np.hstack([2.0 * points, np.ones((len(points), 1))])
    sol, *_ = np.linalg.lstsq(A, np.einsum("ij,ij->i", points, points), rcond=None)
    res = least_squares(lambda c: np.linalg.norm(points - c, axis=1) - radius, sol[:3], method="lm", max_nfev=100)
    return res.x, float(np.sqrt(np.mean(res.fun**2)))


def camera_points(frame: RGBDFrame, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame points (N, 3) (OpenCV optical frame, metres) and colours (N, 3) in [0, 1]
    of the pixels of ``frame`` with a depth return; no camera pose needed."""
    depth = np.asarray(frame.depth)
    rgb = np.asarray(frame.rgb)
    K = intrinsics
    if depth.shape != (K.height, K.width) or rgb.shape != (K.height, K.width, 3):
        raise InputError(f"Expected a {K.width}x{K.height} frame, got depth {depth.shape} and rgb {rgb.shape}.")
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    z = depth[v, u].astype(np.float64)
    pts = np.column_stack([(u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z])
    return pts, rgb[v, u].astype(np.float64) / 255.0


def _sphere_candidates(pts: np.ndarray, radius: float, min_points: int, max_candidates: int = 4) -> list[np.ndarray]:
    """Centres of the clusters of ``pts`` (N, 3) shaped like a sphere of ``radius``."""
    out = []
    for idx in euclidean_clusters(pts, max(0.0015, 0.5 * radius), min_points)[: 3 * max_candidates]:
        cl = pts[idx]
        # no wider than the sphere (a seen cap spans at most its diameter; 20 % for noise)
        if np.ptp(cl, axis=0).max() > 2.4 * radius:
            continue
        centre, rms = fit_sphere(cl.astype(float), radius)
        # the camera (at the origin) sees the near cap: the centre lies beyond it
        behind = np.linalg.norm(centre) > np.mean(np.linalg.norm(cl, axis=1))
        if behind and rms < 0.15 * radius and np.all(np.linalg.norm(cl - centre, axis=1) < 1.5 * radius):
            out.append(centre)
        if len(out) == max_candidates:
            break
    return out


def target_centres(
    points_camera: np.ndarray,
    colours: np.ndarray,
    *,
    thresholds: ColourThresholds | None = None,
    radius: float | None = None,
    min_points: int = 20,
    target: SphereTarget | None = None,
) -> dict[str, np.ndarray]:
    """Sphere centres (camera frame, (3,) each) of the target seen in a camera-frame cloud.

    Per colour, the clusters shaped like the target's spheres are candidates; when a colour
    has several (a ring or peg of that colour can leave a round patch), the combination whose
    pairwise distances best match the model is kept, and a sphere that cannot be made to
    match within :data:`MAX_LAYOUT_RESIDUAL` is dropped. Spheres not seen (fewer than
    ``min_points`` of the colour, no sphere-shaped cluster) are left out.
    """
    tgt = target or DEFAULT_TARGET
    r = tgt.radius if radius is None else radius
    th = thresholds or ColourThresholds()
    keep = saturated_mask(colours, th)  # cheap pass first: a frame is mostly board
    points_camera, colours = points_camera[keep], colours[keep]
    labels = classify_colours(colours, th)
    from autosurg.world import RING_COLOURS  # local: vocabulary order of the labels

    cands: dict[str, list[np.ndarray]] = {}
    for colour in tgt.spheres:
        pts = points_camera[labels == RING_COLOURS.index(colour)]
        if len(pts) >= min_points:
            spheres = _sphere_candidates(pts, r, min_points)
            if spheres:
                cands[colour] = spheres
    if not cands:
        return {}
    model = tgt.model()
    names = list(cands)
    best: tuple[np.ndarray, ...] | None = None
    best_err = np.inf
    for combo in product(*(cands[c] for c in names)):  # at most 4^4 combinations
        err = _layout_error(names, combo, model)
        if err < best_err:
            best, best_err = combo, err
    # every colour has at least one candidate, each a finite centre (a fit with a finite RMS), so
    # the product has a combination and its error is finite: one was taken
    assert best is not None
    found = dict(zip(names, best, strict=True))
    # drop the worst-matching sphere until the rest fit the model's geometry
    while len(found) > 3 and _layout_residual(found, model) > MAX_LAYOUT_RESIDUAL:
        # the worst sphere is the one whose removal leaves the best-fitting rest
        worst = min(found, key=lambda c: _layout_residual({k: v for k, v in found.items() if k != c}, model))
        found.pop(worst)
    if len(found) >= 3 and _layout_residual(found, model) > MAX_LAYOUT_RESIDUAL:
        return {}  # three spheres that do not match: which one is wrong cannot be told
    return found


def _layout_error(names: list[str], centres: Sequence[np.ndarray], model: dict[str, np.ndarray]) -> float:
    """Sum of squared pairwise-distance mismatches (m^2) of detected centres against the model."""
    err = 0.0
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            d_meas = float(np.linalg.norm(centres[i] - centres[j]))
            d_model = float(np.linalg.norm(model[names[i]] - model[names[j]]))
            err += (d_meas - d_model) ** 2
    return float(err)


def _layout_residual(found: dict[str, np.ndarray], model: dict[str, np.ndarray]) -> float:
    """Largest point residual (m) of the rigid fit of the model to the found centres (0 for < 3)."""
    names = list(found)
    if len(names) < 3:
        return 0.0
    if len(names) == 3:
        # three points always admit a rigid fit up to their distances: use those
        return float(np.sqrt(_layout_error(names, [found[c] for c in names], model)))
    src = np.array([model[c] for c in names])
    dst = np.array([found[c] for c in names])
    T = kabsch(src, dst)
    return float(np.max(np.linalg.norm(src @ T[:3, :3].T + T[:3, 3] - dst, axis=1)))


def target_pose(centres: dict[str, np.ndarray], target: SphereTarget | None = None) -> np.ndarray | None:
    """``T_camera_target`` (4, 4) from at least three sphere centres, or None."""
    model = (target or DEFAULT_TARGET).model()
    names = [c for c in model if c in centres]
    if len(names) < 3:
        return None
    return kabsch(np.array([model[c] for c in names]), np.array([centres[c] for c in names]))


def calibrate_hand_eye(
    T_world_tool: list[np.ndarray],
    T_camera_target: list[np.ndarray],
    centres: list[dict[str, np.ndarray]] | None = None,
    target: SphereTarget | None = None,
) -> HandEyeResult:
    """Estimate ``T_world_camera`` and ``T_tool_target`` from paired poses.

    Parameters
    ----------
    T_world_tool : K transforms (4, 4), tool poses from the arm's kinematics, K >= 10
    T_camera_target : K transforms (4, 4), target poses measured by the camera
    centres : optional K dicts colour -> sphere centre (3,) in the camera frame; when given,
        the refinement uses these measured points, else the target model placed by
        ``T_camera_target``.
    target : the target's sphere layout (default :data:`DEFAULT_TARGET`)

    Raises
    ------
    InputError
        for fewer than :data:`MIN_POSES` poses, mismatched lists, or poses whose rotations
        do not span two independent axes (the problem is then not observable).
    """
    A = [np.asarray(T, dtype=float) for T in T_world_tool]
    B = [np.asarray(T, dtype=float) for T in T_camera_target]
    if len(A) != len(B):
        raise InputError(f"Expected as many tool poses as target poses, got {len(A)} and {len(B)}.")
    if len(A) < MIN_POSES:
        raise InputError(f"Hand-eye calibration needs at least {MIN_POSES} poses, got {len(A)}.")
    if any(T.shape != (4, 4) or not np.all(np.isfinite(T)) for T in A + B):
        raise InputError("Expected finite (4, 4) transforms for every tool and target pose.")
    rel = [Rotation.from_matrix(A[0][:3, :3].T @ T[:3, :3]).as_rotvec() for T in A[1:]]
    axes = np.array([r / np.linalg.norm(r) for r in rel if np.linalg.norm(r) > np.radians(2.0)])
    if len(axes) < 2 or np.linalg.svd(axes, compute_uv=False)[1] < 0.1:
        raise InputError(
            "The tool poses must rotate about at least two different axes (by more than 2 deg) for hand-eye calibration."
        )

    # Eye-to-hand: OpenCV's gripper2base inputs take T_tool_world, and it returns T_world_camera.
    inv = [np.linalg.inv(T) for T in A]
    R_cw, t_cw = cv2.calibrateHandEye(
        [T[:3, :3] for T in inv],
        [T[:3, 3] for T in inv],
        [T[:3, :3] for T in B],
        [T[:3, 3] for T in B],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    X0 = _transform(R_cw, t_cw.reshape(3))
    Ys = [np.linalg.inv(Ai) @ X0 @ Bi for Ai, Bi in zip(A, B, strict=True)]
    # average the per-pose Y estimates: chordal mean of rotations, mean of translations
    Y0 = _transform(
        Rotation.from_matrix(np.array([Y[:3, :3] for Y in Ys])).mean().as_matrix(),
        np.mean([Y[:3, 3] for Y in Ys], axis=0),
    )

    model = (target or DEFAULT_TARGET).model()
    obs: list[tuple[int, np.ndarray, np.ndarray]] = []  # (pose, model point, measured camera point)
    for i, Bi in enumerate(B):
        meas = centres[i] if centres is not None else {c: Bi[:3, :3] @ p + Bi[:3, 3] for c, p in model.items()}
        for c, m in meas.items():
            obs.append((i, model[c], np.asarray(m, dtype=float)))
    pose_idx = np.array([o[0] for o in obs])
    S = np.array([o[1] for o in obs])
    M = np.array([o[2] for o in obs])
    RA = np.array([T[:3, :3] for T in A])[pose_idx]
    tA = np.array([T[:3, 3] for T in A])[pose_idx]

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = _transform(Rotation.from_rotvec(x[0:3]).as_matrix() @ X0[:3, :3], X0[:3, 3] + x[3:6])
        Y = _transform(Rotation.from_rotvec(x[6:9]).as_matrix() @ Y0[:3, :3], Y0[:3, 3] + x[9:12])
        return X, Y

    def residual(x: np.ndarray) -> np.ndarray:
        X, Y = unpack(x)
        world_from_arm = np.einsum("nij,nj->ni", RA, S @ Y[:3, :3].T + Y[:3, 3]) + tA
        world_from_cam = M @ X[:3, :3].T + X[:3, 3]
        return (world_from_arm - world_from_cam).ravel()

    sol = least_squares(residual, np.zeros(12), method="lm", max_nfev=400)
    X, Y = unpack(sol.x)
    return HandEyeResult(X, Y, float(np.sqrt(np.mean(sol.fun.reshape(-1, 3) ** 2) * 3)), len(A), 0, len(obs))


def calibrate_from_views(
    views: Sequence[tuple[np.ndarray | Pose, RGBDFrame | None]],
    intrinsics: CameraIntrinsics,
    target: SphereTarget | None = None,
    *,
    thresholds: ColourThresholds | None = None,
) -> HandEyeResult:
    """Hand-eye calibration from raw views of a target carried by an arm.

    Parameters
    ----------
    views : pairs (measured tool pose ``T_world_tool`` as (4, 4) or :class:`Pose`, RGB-D
        frame or None for a dropped frame), one per arm pose; the tool pose is what the
        arm's kinematics report at the frame's time
    intrinsics : the camera's intrinsics (the frames' size)
    target : the carried target's layout in its own frame (default :data:`DEFAULT_TARGET`);
        its mounting on the tool (``T_tool_target``) is estimated, not needed
    thresholds : colour thresholds of the sphere colours

    Returns
    -------
    HandEyeResult over the views where at least three spheres were found (``rejected``
    counts the others).

    Raises
    ------
    InputError
        fewer than :data:`MIN_POSES` usable views, poses that do not rotate about two axes,
        malformed poses or frames.
    """
    tgt = target or DEFAULT_TARGET
    A, B, C = [], [], []
    rejected = 0
    for pose, frame in views:
        T = pose.as_matrix() if isinstance(pose, Pose) else np.asarray(pose, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError(f"Expected each tool pose as a finite (4, 4) transform or a Pose, got shape {T.shape}.")
        if frame is None:
            rejected += 1
            continue
        pts, cols = camera_points(frame, intrinsics)
        centres = target_centres(pts, cols, thresholds=thresholds, target=tgt)
        Tct = target_pose(centres, tgt)
        if Tct is None:
            rejected += 1
            continue
        A.append(T)
        B.append(Tct)
        C.append(centres)
    if len(A) < MIN_POSES:
        raise InputError(
            f"Hand-eye calibration needs at least {MIN_POSES} views with the target seen, got {len(A)} of {len(views)}."
        )
    res = calibrate_hand_eye(A, B, C, target=tgt)
    return HandEyeResult(res.T_world_camera, res.T_tool_target, res.rms, res.poses, rejected, res.spheres)


def pose_error(T_est: np.ndarray, T_true: np.ndarray, points: np.ndarray) -> tuple[float, float, float]:
    """Errors of an estimated ``T_world_camera`` against the truth.

    Returns
    -------
    mean_mm : mean displacement (mm) of ``points`` (N, 3), world frame, when mapped through
        the estimate instead of the truth (``T_est T_true^-1 p - p``): what a perceived
        position on the board is off by
    translation_mm : camera position error (mm)
    rotation_deg : rotation error (deg)
    """
    D = T_est @ np.linalg.inv(T_true)
    moved = points @ D[:3, :3].T + D[:3, 3]
    mean_mm = float(np.mean(np.linalg.norm(moved - points, axis=1)) * 1e3)
    trans = float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) * 1e3)
    rot = float(np.degrees(Rotation.from_matrix(D[:3, :3]).magnitude()))
    return mean_mm, trans, rot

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
in the target frame (:data:`TARGET_SPHERES`): each sphere is found by colour in the camera-
frame cloud and its centre by a known-radius sphere fit, so correspondences need no
matching and spheres look the same from every side.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from autosurg.world import InputError

from .cloud import euclidean_clusters
from .colour import ColourThresholds, classify_colours

#: Target spheres: colour class -> centre in the target frame (m). Our own design.
TARGET_SPHERES: dict[str, tuple[float, float, float]] = {
    "red": (0.012, 0.0, 0.0),
    "green": (-0.006, 0.010, 0.0),
    "blue": (-0.006, -0.010, 0.0),
    "yellow": (0.0, 0.002, 0.012),
}
TARGET_SPHERE_RADIUS = 0.0025
MIN_POSES = 10


@dataclass(frozen=True)
class HandEyeResult:
    """Calibration outcome.

    Attributes
    ----------
    T_world_camera : (4, 4) camera pose in the world frame
    T_tool_target : (4, 4) target pose in the tool frame
    rms : float, metres, RMS of the refined point residuals
    poses : int, poses used
    """

    T_world_camera: np.ndarray
    T_tool_target: np.ndarray
    rms: float
    poses: int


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
    return res.x, float(np.sqrt(np.mean(res.fun ** 2)))


def target_centres(points_camera: np.ndarray, colours: np.ndarray, *, thresholds: ColourThresholds | None = None,
                   radius: float = TARGET_SPHERE_RADIUS, min_points: int = 20) -> dict[str, np.ndarray]:
    """Sphere centres (camera frame, (3,) each) of the target seen in a camera-frame cloud.

    Spheres not seen (fewer than ``min_points`` of the colour, or a poor fit) are left out.
    """
    th = thresholds or ColourThresholds()
    labels = classify_colours(colours, th)
    from autosurg.world import RING_COLOURS  # local: vocabulary order of the labels

    found = {}
    for colour in TARGET_SPHERES:
        pts = points_camera[labels == RING_COLOURS.index(colour)]
        if len(pts) < min_points:
            continue
        clusters = euclidean_clusters(pts, 0.0015, min_points)
        if not clusters:
            continue
        centre, rms = fit_sphere(pts[clusters[0]].astype(float), radius)
        if rms < 0.3 * radius:
            found[colour] = centre
    return found


def target_pose(centres: dict[str, np.ndarray]) -> np.ndarray | None:
    """``T_camera_target`` (4, 4) from at least three sphere centres, or None."""
    names = [c for c in TARGET_SPHERES if c in centres]
    if len(names) < 3:
        return None
    return kabsch(np.array([TARGET_SPHERES[c] for c in names]), np.array([centres[c] for c in names]))


def calibrate_hand_eye(T_world_tool: list[np.ndarray], T_camera_target: list[np.ndarray],
                       centres: list[dict[str, np.ndarray]] | None = None) -> HandEyeResult:
    """Estimate ``T_world_camera`` and ``T_tool_target`` from paired poses.

    Parameters
    ----------
    T_world_tool : K transforms (4, 4), tool poses from the arm's kinematics, K >= 10
    T_camera_target : K transforms (4, 4), target poses measured by the camera
    centres : optional K dicts colour -> sphere centre (3,) in the camera frame; when given,
        the refinement uses these measured points, else the target model placed by
        ``T_camera_target``.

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
        raise InputError("The tool poses must rotate about at least two different axes (by more than 2 deg) for hand-eye calibration.")

    # Eye-to-hand: OpenCV's gripper2base inputs take T_tool_world, and it returns T_world_camera.
    inv = [np.linalg.inv(T) for T in A]
    R_cw, t_cw = cv2.calibrateHandEye([T[:3, :3] for T in inv], [T[:3, 3] for T in inv],
                                      [T[:3, :3] for T in B], [T[:3, 3] for T in B], method=cv2.CALIB_HAND_EYE_PARK)
    X0 = _transform(R_cw, t_cw.reshape(3))
    Ys = [np.linalg.inv(Ai) @ X0 @ Bi for Ai, Bi in zip(A, B)]
    # average the per-pose Y estimates: chordal mean of rotations, mean of translations
    Y0 = _transform(Rotation.from_matrix(np.array([Y[:3, :3] for Y in Ys])).mean().as_matrix(),
                    np.mean([Y[:3, 3] for Y in Ys], axis=0))

    model = {c: np.array(p) for c, p in TARGET_SPHERES.items()}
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
    return HandEyeResult(X, Y, float(np.sqrt(np.mean(sol.fun.reshape(-1, 3) ** 2) * 3)), len(A))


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

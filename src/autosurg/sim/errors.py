"""An episode's hidden errors, drawn from a :class:`~autosurg.sim.realism.RealismProfile` and a seed.

Conventions
-----------
* Joint offsets: ``q_true = q_reading + joint_offsets`` (the encoders are off by a constant);
  the physics moves the true joints, the robot reads and commands the other side.
* RCM offset: the true remote centre is the nominal one translated by ``rcm_offset`` (world
  frame, m); the nominal kinematics (:class:`SceneLayout`) is what the robot believes.
* Camera mount: the true ``T_world_camera`` is the nominal one with its position moved by
  ``camera_offset`` (world, m) and its orientation turned by ``camera_rotation`` (rotation
  vector, world frame, rad) about the camera centre.
* Static tip error of a pose ``P``: ``|p(true tip) - p(P)|`` when the arm is commanded to ``P``
  (nominal IK, then the true joints and RCM); it equals the distance between the true tip
  and the forward kinematics of the (noise-free) readings.

Drawing (:func:`draw_errors`): offsets are Gaussian with the profile's standard deviations;
with ``tip_error_mm = (lo, hi)`` the offsets of an arm are scaled together by one factor,
drawn uniformly among the factors that keep the static tip error at every pose of
:func:`workspace_poses` within ``[lo + h, hi - h]``, where ``h`` bounds the backlash's
contribution (so the total error stays in ``[lo, hi]``); a draw whose error varies too much
over the workspace for that is drawn again (budget :data:`DRAW_BUDGET`). All draws come from
``numpy.random.default_rng([seed, STREAM_ERRORS])``, independent of the fault injector's and
the camera's streams.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from autosurg.world import ARMS, InputError
from autosurg.world.scene import HANDOVER_POINT, RING_TUBE_RADIUS

from .kinematics import jacobian
from .layout import SceneLayout, tool_down_pose
from .realism import RealismProfile

#: Seed-sequence tags of the error model's random streams.
STREAM_ERRORS, STREAM_READINGS = 0x5EA1, 0x5EA2
#: Draws of one arm's offsets before giving up.
DRAW_BUDGET = 300
#: Slack kept inside the tip-error range for what the grid of poses does not sample (m).
GRID_MARGIN = 5e-5


def workspace_poses(layout: SceneLayout, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """The task workspace over which the tip error is controlled: tool-down poses over the
    arm's half of the board, x in 10-90 mm from the centre line, y in +-50 mm, tool tip
    1.5, 20 and 40 mm above the board, the jaw hinge turned 0, 90, 180 and 270 deg from the
    home heading (grasps happen at any angle round a ring): 144 poses, corners included.

    Returns
    -------
    T : array, shape (n, 4, 4), ``T_world_tip`` of the poses
    q : array, shape (n, 6), their nominal joints (IK of the nominal kinematics)
    """
    return _workspace(arm, layout.T_world_rcm[arm].tobytes())


@lru_cache(maxsize=8)
def _workspace(arm: str, rcm_bytes: bytes) -> tuple[np.ndarray, np.ndarray]:
    from .kinematics import PSMKinematics

    T_world_rcm = np.frombuffer(rcm_bytes).reshape(4, 4)
    kin = PSMKinematics(arm, T_world_rcm)
    side = -1.0 if T_world_rcm[0, 3] < 0 else 1.0
    yaw = -side * np.pi / 2
    poses, qs = [], []
    for turn in range(4):
        q = None
        for z in (RING_TUBE_RADIUS, 0.02, HANDOVER_POINT[2]):  # grasp of a ring on the board, mid-air, hand-over
            for y in np.linspace(-0.05, 0.05, 3):
                for x in np.linspace(0.01, 0.09, 4):
                    T = tool_down_pose(np.array([side * x, y, z]), yaw + turn * np.pi / 2)
                    q = kin.inverse(T, q_seed=q)  # warm-started along the grid
                    poses.append(T)
                    qs.append(q)
    T_all, q_all = np.array(poses), np.array(qs)
    T_all.flags.writeable = q_all.flags.writeable = False
    return T_all, q_all


@dataclass(frozen=True)
class ArmErrors:
    """One arm's hidden errors (see the module conventions).

    Attributes
    ----------
    joint_offsets : array, shape (6,), rad (m for the insertion)
    rcm_offset : array, shape (3,), world frame, m
    backlash : array, shape (6,), play widths (rad, m for the insertion)
    encoder_noise : array, shape (6,), reading standard deviations
    static_tip_error : (min, median, max) over :func:`workspace_poses`, m
    """

    joint_offsets: np.ndarray
    rcm_offset: np.ndarray
    backlash: np.ndarray
    encoder_noise: np.ndarray
    static_tip_error: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class EpisodeErrors:
    """The hidden errors of one episode (ground truth: never for the supervisor)."""

    profile: RealismProfile
    seed: int
    arms: dict[str, ArmErrors]
    camera_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    camera_rotation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    white_balance: np.ndarray = field(default_factory=lambda: np.ones(3))
    brightness: float = 1.0
    drift_phase: float = 0.0
    jaw_noise: float = 0.0

    def true_layout(self, layout: SceneLayout) -> SceneLayout:
        """The layout as it really is: RCMs and camera moved by the hidden offsets."""
        rcm = {}
        for a, T in layout.T_world_rcm.items():
            T = T.copy()
            T[:3, 3] += self.arms[a].rcm_offset
            rcm[a] = T
        cam = layout.T_world_camera.copy()
        cam[:3, :3] = _rotvec_matrix(self.camera_rotation) @ cam[:3, :3]
        cam[:3, 3] += self.camera_offset
        return dataclasses.replace(layout, T_world_rcm=rcm, T_world_camera=cam)

    def lighting(self, t: float) -> np.ndarray:
        """Per-channel colour gain (3,) at simulated time ``t`` (s): white balance times the
        episode's brightness times the slow drift."""
        c = self.profile.camera
        drift = 1.0 + c.brightness_drift * np.sin(2 * np.pi * t / c.drift_period_s + self.drift_phase)
        return self.white_balance * self.brightness * drift

    def report(self) -> dict[str, Any]:
        """Profile and drawn values as plain data, for the episode log and the report."""
        arms = {}
        for a, e in self.arms.items():
            arms[a] = {
                "joint_offsets": _joint_units(e.joint_offsets),
                "rcm_offset_mm": [round(float(v) * 1e3, 4) for v in e.rcm_offset],
                "backlash": _joint_units(e.backlash),
                "static_tip_error_mm": dict(
                    zip(("min", "median", "max"), (round(v * 1e3, 4) for v in e.static_tip_error), strict=True)
                ),
            }
        return {
            "profile": self.profile.name,
            "description": self.profile.description,
            "seed": self.seed,
            "fields": self.profile.to_dict(),
            "drawn": {
                "arms": arms,
                "camera_offset_mm": [round(float(v) * 1e3, 4) for v in self.camera_offset],
                "camera_rotation_deg": round(float(np.degrees(np.linalg.norm(self.camera_rotation))), 4),
                "white_balance": [round(float(v), 5) for v in self.white_balance],
                "brightness": round(self.brightness, 5),
                "drift_phase_rad": round(self.drift_phase, 5),
            },
            "note": "hidden errors of the simulated world (ground truth): the supervisor never reads them",
        }


def _joint_units(v: np.ndarray) -> dict[str, float]:
    from .kinematics import JOINT_NAMES

    return {
        (f"{n}_mm" if i == 2 else f"{n}_deg"): round(float(v[i] * 1e3 if i == 2 else np.degrees(v[i])), 5)
        for i, n in enumerate(JOINT_NAMES)
    }


def _rotvec_matrix(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    if th < 1e-15:
        return np.eye(3)
    k = np.asarray(w) / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def static_tip_errors(
    T_world_rcm: np.ndarray, T_poses: np.ndarray, q_poses: np.ndarray, joint_offsets: np.ndarray, rcm_offset: np.ndarray
) -> np.ndarray:
    """Static tip error (m), shape (n,), at poses ``T_poses`` (n, 4, 4) with nominal joints
    ``q_poses`` (n, 6) for an arm whose nominal RCM is ``T_world_rcm`` (4, 4)."""
    tips = _tip_positions(np.asarray(q_poses) + joint_offsets) @ T_world_rcm[:3, :3].T + T_world_rcm[:3, 3] + rcm_offset
    return np.linalg.norm(tips - np.asarray(T_poses)[:, :3, 3], axis=1)


def _tip_positions(q: np.ndarray) -> np.ndarray:
    """Tool-tip positions (n, 3), RCM frame, of joints ``q`` (n, 6): the DH chain of
    :func:`autosurg.sim.kinematics.fk_frames`, batched."""
    from .kinematics import _A_FIXED, _D_OFF, _REVOLUTE, _T_TIP, _THETA_OFF

    theta = _THETA_OFF + np.where(_REVOLUTE, q, 0.0)
    d = _D_OFF + np.where(_REVOLUTE, 0.0, q)
    c, s = np.cos(theta), np.sin(theta)
    L = np.broadcast_to(_A_FIXED, (len(q), 6, 4, 4)).copy()
    L[..., 0] = _A_FIXED[None, :, :, 0] * c[..., None] + _A_FIXED[None, :, :, 1] * s[..., None]
    L[..., 1] = -_A_FIXED[None, :, :, 0] * s[..., None] + _A_FIXED[None, :, :, 1] * c[..., None]
    L[..., 3] = _A_FIXED[None, :, :, 2] * d[..., None] + _A_FIXED[None, :, :, 3]
    T = L[:, 0]
    for i in range(1, 6):
        T = T @ L[:, i]
    return (T @ _T_TIP)[:, :3, 3]


def backlash_bound(q_poses: np.ndarray, backlash: np.ndarray) -> float:
    """Largest tip displacement (m) the backlash can add at the poses ``q_poses`` (n, 6):
    half the play of each of joints 1-3 along its (mutually orthogonal) tip motion."""
    if not np.any(backlash[:3]):
        return 0.0
    worst = 0.0
    for q in q_poses:
        cols = np.linalg.norm(jacobian(q)[:3, :3], axis=0) * backlash[:3] / 2
        worst = max(worst, float(np.sqrt(np.sum(cols**2))))
    return worst


def _draw_arm(
    profile: RealismProfile, layout: SceneLayout, arm: str, rng: np.random.Generator, where: str
) -> ArmErrors:
    k = profile.kinematics
    deg, mm = np.radians(1.0), 1e-3
    sigma = np.array(
        [
            k.outer_offset_deg * deg,
            k.outer_offset_deg * deg,
            k.insertion_offset_mm * mm,
            k.wrist_offset_deg * deg,
            k.wrist_offset_deg * deg,
            k.wrist_offset_deg * deg,
        ]
    )
    backlash = np.array(
        [k.backlash_outer_deg * deg, k.backlash_outer_deg * deg, k.backlash_insertion_mm * mm, 0.0, 0.0, 0.0]
    )
    noise = np.array([k.encoder_noise_deg * deg] * 2 + [k.encoder_noise_mm * mm] + [k.encoder_noise_deg * deg] * 3)
    T_rcm = layout.T_world_rcm[arm]
    T_poses, q_poses = workspace_poses(layout, arm)
    if k.tip_error_mm is None:
        dq, dp = rng.standard_normal(6) * sigma, rng.standard_normal(3) * k.rcm_offset_mm * mm
        e = static_tip_errors(T_rcm, T_poses, q_poses, dq, dp)
        return ArmErrors(dq, dp, backlash, noise, (float(e.min()), float(np.median(e)), float(e.max())))
    if not np.any(sigma) and k.rcm_offset_mm == 0:
        raise InputError(f"{where}: field kinematics.tip_error_mm needs a non-zero offset sigma to scale.")
    h = backlash_bound(q_poses, backlash) + GRID_MARGIN
    lo, hi = k.tip_error_mm[0] * mm + h, k.tip_error_mm[1] * mm - h
    if lo >= hi or hi <= 0:
        raise InputError(
            f"{where}: field kinematics.tip_error_mm {list(k.tip_error_mm)} leaves no room for the backlash "
            f"(up to {h * 1e3:.2f} mm each side); widen the range or reduce the backlash."
        )
    lo = max(lo, 0.0)
    for _ in range(DRAW_BUDGET):
        dq, dp = rng.standard_normal(6) * sigma, rng.standard_normal(3) * k.rcm_offset_mm * mm
        e1 = static_tip_errors(T_rcm, T_poses, q_poses, dq, dp)
        if e1.min() <= 1e-9:
            continue
        s_lo, s_hi = lo / e1.min(), hi / e1.max()
        if s_lo > s_hi:
            continue  # the error varies too much over the workspace for the range
        s = rng.uniform(s_lo, s_hi)
        e = static_tip_errors(T_rcm, T_poses, q_poses, s * dq, s * dp)
        if e.min() >= lo - 1e-7 and e.max() <= hi + 1e-7:  # the scaling is nearly linear: check it
            return ArmErrors(s * dq, s * dp, backlash, noise, (float(e.min()), float(np.median(e)), float(e.max())))
    raise InputError(
        f"{where}: no draw of its offsets keeps the tip error within {list(k.tip_error_mm)} mm over the workspace "
        f"in {DRAW_BUDGET} tries; widen kinematics.tip_error_mm or raise kinematics.rcm_offset_mm (a constant error)."
    )


def draw_errors(profile: RealismProfile, layout: SceneLayout, seed: int) -> EpisodeErrors:
    """The hidden errors of an episode with ``profile`` on ``layout``, from ``seed``."""
    where = f"realism profile {profile.name!r}"
    if profile.is_ideal:
        zero = ArmErrors(np.zeros(6), np.zeros(3), np.zeros(6), np.zeros(6))
        errs = EpisodeErrors(profile, int(seed), {a: zero for a in ARMS})
    else:
        rng = np.random.default_rng([int(seed), STREAM_ERRORS])
        arms = {a: _draw_arm(profile, layout, a, rng, where) for a in ARMS}
        cal = profile.calibration
        offset = rng.standard_normal(3) * cal.camera_mount_mm * 1e-3
        rotation = rng.standard_normal(3) * np.radians(cal.camera_mount_deg)
        errs = EpisodeErrors(profile, int(seed), arms, offset, rotation)
    c = profile.camera
    if c.white_balance or c.brightness or c.brightness_drift:
        rng_l = np.random.default_rng([int(seed), STREAM_ERRORS, 1])
        wb = np.clip(1.0 + rng_l.standard_normal(3) * c.white_balance, 0.5, 1.5)
        b = float(np.clip(1.0 + rng_l.standard_normal() * c.brightness, 0.5, 1.5))
        errs = dataclasses.replace(errs, white_balance=wb, brightness=b, drift_phase=float(rng_l.uniform(0, 2 * np.pi)))
    return dataclasses.replace(errs, jaw_noise=float(np.radians(profile.kinematics.jaw_noise_deg)))


__all__ = [
    "ArmErrors",
    "DRAW_BUDGET",
    "EpisodeErrors",
    "STREAM_ERRORS",
    "STREAM_READINGS",
    "backlash_bound",
    "draw_errors",
    "static_tip_errors",
    "workspace_poses",
]

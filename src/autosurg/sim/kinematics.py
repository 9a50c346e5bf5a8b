"""dVRK PSM kinematics (modified Denavit-Hartenberg), usable without MuJoCo.

Conventions
-----------
* Joint vector ``q``, shape (6,): outer yaw, outer pitch (rad), insertion (m), instrument
  roll, wrist pitch, wrist yaw (rad). The jaw angle is separate (it does not move the tip).
* Modified DH (Craig): ``T_{i-1,i} = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i)``,
  with the table of DESIGN.md (from the dVRK configuration files), see :data:`PSM_DH`.
* All transforms here are in the arm's remote-centre-of-motion frame ``rcm`` (``T_rcm_tip``);
  :class:`PSMKinematics` maps them to the world frame with a fixed ``T_world_rcm``.
* Tool tip frame: z is the approach direction (out of the jaws), x is the jaw hinge axis
  (a rod lying along x is pinched when the jaws close), y is the closing direction.

Check value (DESIGN.md): ``q = (0, 0, 0.12, 0, 0, 0)`` puts the origin of the frame after
joint 6 at (0, 0, -0.1135) m in the RCM frame; the tool tip is a further jaw length
(0.0102 m) along the shaft, at (0, 0, -0.1237) m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autosurg.world import InputError, Pose

from ._kinematics_kernels import FK_FUNCTIONS, SOLVE_FUNCTIONS

#: One row per joint: (kind, alpha, a, d_or_theta_constant, offset). For a revolute joint
#: theta = q + offset and d = constant; for the prismatic joint d = q + offset, theta = constant.
PSM_DH: tuple[tuple[str, float, float, float, float], ...] = (
    ("R", np.pi / 2, 0.0, 0.0, np.pi / 2),
    ("R", -np.pi / 2, 0.0, 0.0, -np.pi / 2),
    ("P", np.pi / 2, 0.0, 0.0, -0.4318),
    ("R", 0.0, 0.0, 0.4162, 0.0),
    ("R", -np.pi / 2, 0.0, 0.0, -np.pi / 2),
    ("R", -np.pi / 2, 0.0091, 0.0, -np.pi / 2),
)
JOINT_NAMES: tuple[str, ...] = ("outer_yaw", "outer_pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")
#: Joint limits, shape (6, 2): lower, upper (rad, and m for the insertion).
JOINT_LIMITS: np.ndarray = np.array(
    [
        np.radians([-91.0, 91.0]),
        np.radians([-53.0, 53.0]),
        [0.0, 0.24],
        np.radians([-260.0, 260.0]),
        np.radians([-80.0, 80.0]),
        np.radians([-80.0, 80.0]),
    ]
)
JOINT_LIMITS.flags.writeable = False
#: Jaw opening limits (rad).
JAW_LIMITS: tuple[float, float] = (float(np.radians(-20.0)), float(np.radians(80.0)))
#: Rotation from the frame after joint 6 to the tool-tip frame.
TOOL_ROTATION: np.ndarray = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
TOOL_ROTATION.flags.writeable = False
#: Jaw length beyond the wrist-yaw axis (m), along the tool z axis.
JAW_LENGTH = 0.0102
#: Distance from the RCM to the wrist (frame 4/5 origin) is ``q3 - SHAFT_OFFSET``.
SHAFT_OFFSET = 0.4318 - 0.4162

_REVOLUTE = np.array([kind == "R" for kind, *_ in PSM_DH])
_REVOLUTE.flags.writeable = False

# IK weights and budgets: an orientation error of 1 rad counts like 50 mm of position error.
_ROT_WEIGHT = 0.05
_IK_MAX_ITER = 60
_IK_POS_TOL = 1e-7  # m
_IK_ROT_TOL = 1e-6  # rad


class IKError(InputError):
    """A tool-tip pose the PSM cannot reach within its joint limits."""


# --------------------------------------------------------------------------- pure functions
def _mdh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [[ct, -st, 0.0, a], [st * ca, ct * ca, -sa, -sa * d], [st * sa, ct * sa, ca, ca * d], [0.0, 0.0, 0.0, 1.0]]
    )


def _fixed_parts() -> tuple[np.ndarray, np.ndarray]:
    A = np.stack([_mdh(alpha, a, 0.0, 0.0) for _, alpha, a, _c, _o in PSM_DH])
    tip = np.eye(4)
    tip[:3, :3] = TOOL_ROTATION
    tip[:3, 3] = TOOL_ROTATION[:, 2] * JAW_LENGTH
    return A, tip


_A_FIXED, _T_TIP = _fixed_parts()
_THETA_OFF = np.array([o if k == "R" else c for k, _a, _b, c, o in PSM_DH])
_D_OFF = np.array([c if k == "R" else o for k, _a, _b, c, o in PSM_DH])
# tables shared by every call: read-only, so no caller can change the kinematics by accident
_A_FIXED.flags.writeable = False
_T_TIP.flags.writeable = False
_THETA_OFF.flags.writeable = False
_D_OFF.flags.writeable = False
_REVOLUTE_F = _REVOLUTE.astype(float)
_REVOLUTE_F.flags.writeable = False
_LO = np.ascontiguousarray(JOINT_LIMITS[:, 0])
_HI = np.ascontiguousarray(JOINT_LIMITS[:, 1])
_LO.flags.writeable = False
_HI.flags.writeable = False
_IK_WEIGHTS = np.array([1.0, 1.0, 1.0, _ROT_WEIGHT, _ROT_WEIGHT, _ROT_WEIGHT])
_IK_WEIGHTS.flags.writeable = False
_IK_DAMPING = 1e-6
#: the compiled paths (None without numba: the NumPy references run)
_FK = FK_FUNCTIONS.get("numba")
_SOLVE = SOLVE_FUNCTIONS.get("numba")


def fk_frames(q: np.ndarray) -> np.ndarray:
    """Frames 1..6 and the tool tip in the RCM frame (the compiled kernel of
    :mod:`._kinematics_kernels` when numba imports, else :func:`fk_frames_numpy`).

    Parameters
    ----------
    q : array, shape (6,)

    Returns
    -------
    T : array, shape (7, 4, 4); ``T[i]`` for i < 6 is frame i+1 (its z axis is joint i+1's
        axis), ``T[6]`` is the tool tip.
    """
    if _FK is None:
        return fk_frames_numpy(q)
    q = np.ascontiguousarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"Expected joints of shape (6,), got shape {q.shape}.")
    out = np.empty((7, 4, 4))
    _FK(q, _A_FIXED, _THETA_OFF, _D_OFF, _REVOLUTE_F, _T_TIP, out)
    return out


def fk_frames_numpy(q: np.ndarray) -> np.ndarray:
    """Frames 1..6 and the tool tip in the RCM frame (the NumPy reference of :func:`fk_frames`).

    Parameters
    ----------
    q : array, shape (6,)

    Returns
    -------
    T : array, shape (7, 4, 4); ``T[i]`` for i < 6 is frame i+1 (its z axis is joint i+1's
        axis), ``T[6]`` is the tool tip.
    """
    q = np.asarray(q, dtype=float)
    theta = _THETA_OFF + np.where(_REVOLUTE, q, 0.0)
    d = _D_OFF + np.where(_REVOLUTE, 0.0, q)
    c, s = np.cos(theta), np.sin(theta)
    # link transforms A_i RotZ(theta_i) TransZ(d_i), all six at once
    L = _A_FIXED.copy()
    L[:, :, 0] = _A_FIXED[:, :, 0] * c[:, None] + _A_FIXED[:, :, 1] * s[:, None]
    L[:, :, 1] = -_A_FIXED[:, :, 0] * s[:, None] + _A_FIXED[:, :, 1] * c[:, None]
    L[:, :, 3] = _A_FIXED[:, :, 2] * d[:, None] + _A_FIXED[:, :, 3]
    out = np.empty((7, 4, 4))
    T = L[0]
    out[0] = T
    for i in range(1, 6):
        T = T @ L[i]
        out[i] = T
    out[6] = T @ _T_TIP
    return out


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """Tool-tip transform ``T_rcm_tip``, shape (4, 4), of joints ``q``, shape (6,)."""
    return fk_frames(np.asarray(q, dtype=float))[6]


def jacobian(q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian of the tool tip in the RCM frame, shape (6, 6): rows (v, omega)."""
    return _jacobian_from_frames(fk_frames(np.asarray(q, dtype=float)))


def _jacobian_from_frames(F: np.ndarray) -> np.ndarray:
    p = F[6, :3, 3]
    z = F[:6, :3, 2]
    r = p - F[:6, :3, 3]
    # z x r, written out (np.cross costs more than the rest of an IK iteration)
    zxr = np.stack(
        [
            z[:, 1] * r[:, 2] - z[:, 2] * r[:, 1],
            z[:, 2] * r[:, 0] - z[:, 0] * r[:, 2],
            z[:, 0] * r[:, 1] - z[:, 1] * r[:, 0],
        ]
    )
    J = np.zeros((6, 6))
    J[:3] = np.where(_REVOLUTE, zxr, z.T)
    J[3:] = np.where(_REVOLUTE, z.T, 0.0)
    return J


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad), shape (3,), of a rotation matrix, shape (3, 3)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        return 0.5 * w
    if np.pi - angle < 1e-6:
        # near pi the skew part vanishes: take the axis from the symmetric part
        k = int(np.argmax(np.diag(R)))
        axis = (R[:, k] + np.eye(3)[k]) / np.sqrt(2.0 * (1.0 + R[k, k]))
        return axis * angle
    return w * (angle / (2.0 * np.sin(angle)))


def pose_error(T_target: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Position (m) and orientation (rad) distance between two transforms, shape (4, 4)."""
    dp = float(np.linalg.norm(T_target[:3, 3] - T[:3, 3]))
    dr = float(np.linalg.norm(rotation_log(T_target[:3, :3] @ T[:3, :3].T)))
    return dp, dr


def within_limits(q: np.ndarray, tol: float = 1e-9) -> bool:
    """True when every joint of ``q``, shape (6,), is within :data:`JOINT_LIMITS`."""
    return bool(np.all(q >= JOINT_LIMITS[:, 0] - tol) and np.all(q <= JOINT_LIMITS[:, 1] + tol))


def _geometric_seed(T_target: np.ndarray) -> np.ndarray:
    """Outer joints pointing the shaft at the wrist; the wrist at zero."""
    p, z_tip = T_target[:3, 3], T_target[:3, 2]
    wrist = p - (JAW_LENGTH + PSM_DH[5][2]) * z_tip
    s = float(np.linalg.norm(wrist))
    u = wrist / s if s > 1e-9 else np.array([0.0, 0.0, -1.0])
    q = np.zeros(6)
    q[1] = -np.arcsin(np.clip(u[1], -1.0, 1.0))
    q[0] = np.arctan2(u[0], -u[2])
    q[2] = s + SHAFT_OFFSET
    return q


def _roll_seeds(T_target: np.ndarray) -> list[np.ndarray]:
    """The geometric seeds of :func:`inverse_kinematics`: the shaft pointed at the wrist, the
    instrument at several rolls."""
    base = _geometric_seed(T_target)
    out = []
    for roll in (0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi):
        s = base.copy()
        s[3] = roll
        out.append(s)
    return out


def _solve_from(T_target: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Damped least squares with joint limits (clip after each step), a fixed iteration budget
    (the compiled kernel when numba imports, else :func:`_solve_from_numpy`)."""
    if _SOLVE is None:
        return _solve_from_numpy(T_target, q0)
    q, dp, dr = _SOLVE(
        np.ascontiguousarray(T_target, dtype=float),
        np.ascontiguousarray(q0, dtype=float),
        _LO,
        _HI,
        _IK_WEIGHTS,
        _IK_DAMPING,
        _IK_MAX_ITER,
        _IK_POS_TOL,
        _IK_ROT_TOL,
        _A_FIXED,
        _THETA_OFF,
        _D_OFF,
        _REVOLUTE_F,
        _T_TIP,
    )
    return q, float(dp), float(dr)


def _solve_from_numpy(T_target: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The NumPy reference of :func:`_solve_from`."""
    lo, hi = JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1]
    q = np.clip(q0, lo, hi)
    W = _IK_WEIGHTS
    dp = dr = np.inf
    lam = _IK_DAMPING
    for _ in range(_IK_MAX_ITER):
        F = fk_frames_numpy(q)
        T = F[6]
        e = np.concatenate([T_target[:3, 3] - T[:3, 3], rotation_log(T_target[:3, :3] @ T[:3, :3].T)])
        dp, dr = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if dp < _IK_POS_TOL and dr < _IK_ROT_TOL:
            break
        J = _jacobian_from_frames(F) * W[:, None]
        ew = e * W
        dq = np.linalg.solve(J.T @ J + lam * np.eye(6), J.T @ ew)
        q = np.clip(q + dq, lo, hi)
    return q, dp, dr


def inverse_kinematics(
    T_rcm_tip: np.ndarray,
    q_seed: np.ndarray | None = None,
    pos_tol: float = 1e-6,
    rot_tol: float = 1e-5,
    any_solution: bool = False,
) -> np.ndarray:
    """Joints reaching a tool-tip pose within the joint limits.

    Damped least squares from the seed (the current joints when tracking), then from
    geometric seeds (shaft pointed at the wrist point, several instrument rolls); the
    converged solution closest to ``q_seed`` wins.

    Parameters
    ----------
    T_rcm_tip : array, shape (4, 4), target tool tip in the RCM frame
    q_seed : array, shape (6,), optional warm start
    pos_tol, rot_tol : accepted residual (m, rad)
    any_solution : return the first converged solution (a reachability check: which branch
        does not matter, and the other seeds need not be tried)

    Returns
    -------
    q : array, shape (6,), within :data:`JOINT_LIMITS`

    Raises
    ------
    IKError
        when no solution within the joint limits reaches the pose.
    """
    T_target = np.asarray(T_rcm_tip, dtype=float)
    if T_target.shape != (4, 4) or not np.all(np.isfinite(T_target)):
        raise InputError(f"Expected a finite (4, 4) tool-tip transform, got shape {T_target.shape}.")
    best: np.ndarray | None = None
    best_err = (np.inf, np.inf)
    if q_seed is not None:
        # tracking: the warm start converges nearly always and is then the answer (stay on
        # its branch); the geometric seeds are built only when it does not
        ref = np.asarray(q_seed, dtype=float).copy()
        q, dp, dr = _solve_from(T_target, ref)
        if dp <= pos_tol and dr <= rot_tol:
            return q
        best_err = (dp, dr)
        seeds = _roll_seeds(T_target)
    else:
        seeds = _roll_seeds(T_target)
        ref = seeds[0]
    for seed in seeds:
        q, dp, dr = _solve_from(T_target, seed)
        if dp <= pos_tol and dr <= rot_tol:
            if any_solution:
                return q  # a reachability check: any branch will do
            if best is None or np.linalg.norm(q - ref) < np.linalg.norm(best - ref):
                best = q
        elif dp + _ROT_WEIGHT * dr < best_err[0] + _ROT_WEIGHT * best_err[1]:
            best_err = (dp, dr)
    if best is not None:
        return best
    raise IKError(_explain_unreachable(T_target, best_err))


def _explain_unreachable(T_target: np.ndarray, err: tuple[float, float]) -> str:
    p = T_target[:3, 3]
    wrist = p - (JAW_LENGTH + PSM_DH[5][2]) * T_target[:3, 2]
    dist = float(np.linalg.norm(wrist))
    reach = JOINT_LIMITS[2, 1] - SHAFT_OFFSET
    why = ""
    if dist > reach:
        why = (
            f"the wrist would be {dist * 1000:.1f} mm from the RCM, beyond the insertion range ({reach * 1000:.1f} mm)"
        )
    else:
        q = _geometric_seed(T_target)
        for i in (0, 1):
            lo, hi = JOINT_LIMITS[i]
            if not lo <= q[i] <= hi:
                why = (
                    f"joint {JOINT_NAMES[i]} would need {np.degrees(q[i]):.1f} deg, outside "
                    f"[{np.degrees(lo):.0f}, {np.degrees(hi):.0f}] deg"
                )
                break
        if not why:
            why = "the wrist cannot reach that orientation within its joint limits"
    return (
        f"tool-tip pose at {np.round(p * 1000, 1).tolist()} mm (RCM frame) is out of reach: {why} "
        f"(best residual {err[0] * 1000:.2f} mm, {np.degrees(err[1]):.2f} deg)."
    )


# --------------------------------------------------------------------------- stateful wrapper
@dataclass(frozen=True)
class PSMKinematics:
    """A PSM whose RCM sits at ``T_world_rcm``, shape (4, 4): world-frame FK and IK."""

    name: str
    T_world_rcm: np.ndarray

    def forward(self, q: np.ndarray) -> np.ndarray:
        """``T_world_tip``, shape (4, 4), of joints ``q``, shape (6,)."""
        return self.T_world_rcm @ forward_kinematics(q)

    def forward_pose(self, q: np.ndarray) -> Pose:
        """Tool-tip pose in the world frame."""
        return Pose.from_matrix(self.forward(q))

    def inverse(
        self, T_world_tip: np.ndarray, q_seed: np.ndarray | None = None, any_solution: bool = False
    ) -> np.ndarray:
        """Joints reaching ``T_world_tip``, shape (4, 4); raises :class:`IKError` naming the arm
        (``any_solution``: see :func:`inverse_kinematics`)."""
        T_rcm_tip = np.linalg.inv(self.T_world_rcm) @ np.asarray(T_world_tip, dtype=float)
        try:
            return inverse_kinematics(T_rcm_tip, q_seed, any_solution=any_solution)
        except IKError as exc:
            p = np.asarray(T_world_tip)[:3, 3]
            raise IKError(
                f"{self.name}: pose at {np.round(p * 1000, 1).tolist()} mm (world) is out of reach; "
                + str(exc).split(" is out of reach: ", 1)[-1]
            ) from None

    def inverse_pose(self, pose: Pose, q_seed: np.ndarray | None = None) -> np.ndarray:
        """Joints reaching a world-frame tool-tip :class:`Pose`."""
        return self.inverse(pose.as_matrix(), q_seed)

    def reachable(self, T_world_tip: np.ndarray) -> bool:
        """True when :meth:`inverse` finds a solution."""
        try:
            self.inverse(T_world_tip, any_solution=True)
        except IKError:
            return False
        return True


__all__ = [
    "IKError",
    "JAW_LENGTH",
    "JAW_LIMITS",
    "JOINT_LIMITS",
    "JOINT_NAMES",
    "PSMKinematics",
    "PSM_DH",
    "SHAFT_OFFSET",
    "TOOL_ROTATION",
    "fk_frames",
    "forward_kinematics",
    "inverse_kinematics",
    "jacobian",
    "pose_error",
    "rotation_log",
    "within_limits",
]

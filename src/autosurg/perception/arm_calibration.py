"""Joint calibration of the camera and the arms' kinematics from views of tool-borne targets.

Set-up: a fixed camera; each PSM carries a four-sphere target (:class:`~.handeye.SphereTarget`)
at a known place in its tool-tip frame. At view ``v`` of arm ``a`` the arm reports its joint
readings ``q_v`` and the camera measures the sphere centres ``m_vj`` (camera frame). The
arm's true tool tip is the nominal chain at corrected joints, about a moved remote centre:

    T_world_tip = Trans(rcm_a) T_world_rcm_a FK(q_v + dq_a)          (the correction model)

with constant joint offsets ``dq_a`` (6,) (``q_true = q_reading + dq``) and a remote-centre
offset ``rcm_a`` (3,) (world frame): the error model of a cable-driven dVRK's encoders and
set-up joints (AMBF's challenge models the same hidden offsets). With ``X = T_world_camera``
the sphere ``j`` must appear at ``X^-1 T_world_tip s_j``. :func:`solve_joint_calibration`
finds ``X`` and every arm's ``dq``, ``rcm`` together by nonlinear least squares
(``scipy.optimize.least_squares``) over the camera-frame residuals of every sphere centre,
scaled by :data:`CENTRE_SD`.

Gauge. The views fix the camera *relative to* the arms, not the world: moving the camera
and both remote centres by the same translation, or turning everything about a joint-1
axis (world y: both arms' outer yaw axes are parallel to it) leaves every view unchanged.
The world frame is the board (top at z = 0, z up), so we fix the gauge with two pieces of
evidence: (1) optionally the board plane seen by the camera (:class:`BoardPlane`), which
fixes the camera's height and tilt above the board (hence the vertical translation and
both tilts of the gauge); (2) a weak zero-mean prior on every offset (:class:`OffsetPrior`,
profile-independent sizes, several times the errors of a working dVRK), which picks the
remaining horizontal translation with the smallest offsets. Nothing the task needs depends
on that choice: perception and the corrected arms share the estimated frame, and the
expected accuracy we report is of the tip *as the camera sees it* (``X^-1 tip``), which
the gauge does not move.

Initialisation: the camera from the existing hand-eye solution (the caller passes it), the
offsets at zero. The solution's covariance ``(J^T J)^-1`` (scaled by the fit's reduced
chi-square when that exceeds 1) gives each estimate's standard deviation and, propagated
through the model, the expected accuracy of the corrected tip at any joints
(:func:`expected_tip_sd`). :func:`plausibility_problems` turns residuals and that accuracy
into reasons to reject a calibration.

The kinematic model comes in as callables (:class:`ArmModel`), so this module does not
import the simulator: a real robot's driver passes its own.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeResult, least_squares
from scipy.spatial.transform import Rotation

from autosurg.world import InputError

from .calibration_model import (
    CENTRE_SD,
    JOINT_LABELS,
    MAX_NFEV,
    OUTLIER_SIGMAS,
    PLANE_PATCH,
    PLANE_SD,
    PLAY_JOINTS,
    ROBUST_SCALE,
    ArmCalibration,
    ArmModel,
    ArmView,
    BoardPlane,
    CalibrationRejected,
    JointCalibration,
    OffsetPrior,
    corrected_tip,
)
from .handeye import SphereTarget


def _transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


class _Problem:
    """Parameter layout and residuals: x = [camera rotvec (3), camera shift (3), then per
    arm: its estimated joint offsets (k), its RCM offset (3), its play half-widths (3, when
    estimated)], all relative to the start."""

    def __init__(
        self,
        views: Sequence[ArmView],
        models: Mapping[str, ArmModel],
        T_tool_target: np.ndarray,
        target: SphereTarget,
        X0: np.ndarray,
        prior: OffsetPrior,
        plane: BoardPlane | None,
    ) -> None:
        self.models, self.X0, self.prior, self.plane = models, X0, prior, plane
        self.arms = [a for a in models if any(v.arm == a for v in views)]
        self.mask = np.array(prior.estimate, bool)
        k = int(self.mask.sum())
        self.play = {
            a: prior.play and any(v.arm == a and v.directions is not None and np.any(v.directions) for v in views)
            for a in self.arms
        }
        self.slices, i = {}, 6
        for a in self.arms:
            n = k + 3 + (len(PLAY_JOINTS) if self.play[a] else 0)
            self.slices[a] = slice(i, i + n)
            i += n
        self.n = i
        self.lower = np.full(self.n, -np.inf)
        for a in self.arms:
            if self.play[a]:
                self.lower[self.slices[a].stop - len(PLAY_JOINTS) : self.slices[a].stop] = 0.0  # half-widths >= 0
        model_pts = target.model()
        self.views = list(views)
        self.S, self.M, self.D = [], [], []  # per view: (n_j, 4) tip-frame points, (n_j, 3) measured, (6,) directions
        for v in self.views:
            names = [c for c in model_pts if c in v.centres]
            pts = np.array([model_pts[c] for c in names])
            self.S.append(np.hstack([pts @ T_tool_target[:3, :3].T + T_tool_target[:3, 3], np.ones((len(names), 1))]))
            self.M.append(np.array([np.asarray(v.centres[c], float) for c in names]))
            self.D.append(np.zeros(6) if v.directions is None else np.sign(np.asarray(v.directions, float)))
        self.n_centres = sum(len(m) for m in self.M)
        if plane is not None:
            normal = np.asarray(plane.normal, float)
            foot = -plane.offset * normal  # the plane point nearest the camera centre
            # in-plane axes: the camera's x projected on the plane, then n x u
            u = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
            u /= np.linalg.norm(u)
            w = np.cross(normal, u)
            self.plane_pts = np.array([foot, foot + PLANE_PATCH * u, foot + PLANE_PATCH * w])

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        """Camera (4, 4) and per arm (joint offsets (6,), RCM offset (3,), play half-widths (6,))."""
        X = _transform(Rotation.from_rotvec(x[:3]).as_matrix() @ self.X0[:3, :3], self.X0[:3, 3] + x[3:6])
        k = int(self.mask.sum())
        out = {}
        for a, s in self.slices.items():
            p = x[s]
            dq, h = np.zeros(6), np.zeros(6)
            dq[self.mask] = p[:k]
            if self.play[a]:
                h[list(PLAY_JOINTS)] = p[k + 3 :]
            out[a] = (dq, p[k : k + 3].copy(), h)
        return X, out

    def residuals(self, x: np.ndarray) -> np.ndarray:
        X, offs = self.unpack(x)
        Rt, t = X[:3, :3].T, X[:3, 3]
        res = []
        for v, S, M, D in zip(self.views, self.S, self.M, self.D, strict=True):
            dq, rcm, h = offs[v.arm]
            T = corrected_tip(self.models[v.arm], dq - h * D, rcm, v.joints)
            world = S @ T[:3, :].T
            res.append(((world - t) @ Rt.T - M).ravel() / CENTRE_SD)
        for a in self.arms:
            dq, rcm, h = offs[a]
            res.append((dq / np.asarray(self.prior.joint_sd))[self.mask])
            res.append(rcm / self.prior.rcm_sd)
            if self.play[a]:
                res.append(h[list(PLAY_JOINTS)] / np.asarray(self.prior.play_sd))
        if self.plane is not None:
            res.append((self.plane_pts @ X[:3, :3].T + X[:3, 3])[:, 2] / PLANE_SD)
        return np.concatenate(res)

    def centre_residuals(self, x: np.ndarray) -> list[np.ndarray]:
        """Per view: (n_j, 3) camera-frame centre residuals (m)."""
        r = self.residuals(x)[: 3 * self.n_centres] * CENTRE_SD
        out, i = [], 0
        for M in self.M:
            out.append(r[i : i + 3 * len(M)].reshape(-1, 3))
            i += 3 * len(M)
        return out


def _check_inputs(views: Sequence[ArmView], models: Mapping[str, ArmModel], X0: np.ndarray, min_views: int) -> None:
    X0 = np.asarray(X0, float)
    if X0.shape != (4, 4) or not np.all(np.isfinite(X0)):
        raise InputError(f"Expected the initial T_world_camera as a finite (4, 4) transform, got shape {X0.shape}.")
    for i, v in enumerate(views):
        if v.arm not in models:
            raise InputError(f"View {i} is of arm {v.arm!r}, which has no kinematic model (models: {sorted(models)}).")
        q = np.asarray(v.joints, float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise InputError(f"View {i} of {v.arm}: expected finite joints of shape (6,), got shape {q.shape}.")
        if len(v.centres) < 3 or any(
            np.asarray(c, float).shape != (3,) or not np.all(np.isfinite(c)) for c in v.centres.values()
        ):
            raise InputError(
                f"View {i} of {v.arm}: expected at least 3 finite sphere centres (3,), got {len(v.centres)}."
            )
    for a in models:
        n = sum(v.arm == a for v in views)
        if 0 < n < min_views:
            raise InputError(f"Arm {a} has {n} views of its target; the joint calibration needs at least {min_views}.")
    if not views:
        raise InputError("The joint calibration needs views of at least one arm's target, got none.")


def solve_joint_calibration(
    views: Sequence[ArmView],
    models: Mapping[str, ArmModel],
    target: SphereTarget,
    T_world_camera0: np.ndarray,
    *,
    T_tool_target: np.ndarray | None = None,
    prior: OffsetPrior | None = None,
    plane: BoardPlane | None = None,
    check_joints: Mapping[str, np.ndarray] | None = None,
    min_views: int = 8,
    drop_outliers: bool = True,
) -> JointCalibration:
    """Camera pose and every viewed arm's offsets from views of their targets.

    Parameters
    ----------
    views : the views (any arms of ``models``, in any order)
    models : arm -> :class:`ArmModel`, the nominal kinematics
    target : sphere layout in the target frame; ``T_tool_target`` (4, 4, default identity)
        places it in the tool-tip frame (the same on every arm)
    T_world_camera0 : (4, 4) the start (the hand-eye estimate)
    prior : :class:`OffsetPrior` (default sizes); plane : the board plane, or None
    check_joints : arm -> (n, 6) joints at which to report the expected tip accuracy
        (default: the views' joints)
    min_views : fewest views per arm
    drop_outliers : a robust fit first, then views with a centre more than
        :data:`OUTLIER_SIGMAS` off it are left out of the final least-squares fit

    Raises
    ------
    InputError
        malformed views or models, too few views of an arm.
    """
    _check_inputs(views, models, T_world_camera0, min_views)
    prior = prior or OffsetPrior()
    Y = np.eye(4) if T_tool_target is None else np.asarray(T_tool_target, float)
    X0 = np.asarray(T_world_camera0, float)
    views = list(views)
    keep = list(range(len(views)))
    prob = _Problem(views, models, Y, target, X0, prior, plane)
    dropped: list[int] = []
    if drop_outliers:
        # a robust fit first, so that a grossly wrong view cannot drag the others off
        sol = least_squares(
            prob.residuals,
            _start(prob),
            method="trf",
            x_scale="jac",
            max_nfev=MAX_NFEV,
            loss="soft_l1",
            f_scale=ROBUST_SCALE,
            bounds=(prob.lower, np.inf),
        )
        worst = [float(np.max(np.linalg.norm(r, axis=1))) for r in prob.centre_residuals(sol.x)]
        dropped = [i for i, w in enumerate(worst) if w > OUTLIER_SIGMAS * CENTRE_SD]
        if dropped:
            keep = [i for i in keep if i not in dropped]
            prob = _Problem([views[i] for i in keep], models, Y, target, X0, prior, plane)
            viewed = {v.arm for v in views}
            if any(sum(views[i].arm == a for i in keep) < min_views for a in viewed):
                raise CalibrationRejected(
                    f"{len(dropped)} of {len(views)} calibration views disagree with the kinematic model by more than "
                    f"{OUTLIER_SIGMAS * CENTRE_SD * 1e3:.1f} mm, leaving an arm with fewer than {min_views} views."
                )
        x0 = sol.x if len(sol.x) == prob.n else _start(prob)
    else:
        x0 = _start(prob)
    sol = least_squares(prob.residuals, x0, method="trf", x_scale="jac", max_nfev=MAX_NFEV, bounds=(prob.lower, np.inf))
    return _result(prob, sol, views, keep, dropped, check_joints)


def _start(prob: _Problem, x: np.ndarray | None = None) -> np.ndarray:
    """Start vector: ``x`` (from the same layout) or zeros, the play half-widths just inside
    their bound."""
    x0 = np.zeros(prob.n) if x is None else np.array(x, float)
    return np.where(np.isfinite(prob.lower), np.maximum(x0, 1e-7), x0)


def _covariance(prob: _Problem, sol: OptimizeResult) -> np.ndarray:
    J = sol.jac
    m = 3 * prob.n_centres
    chi2 = float(np.sum(sol.fun[:m] ** 2))
    scale = max(1.0, chi2 / max(1, m - prob.n))
    return np.linalg.pinv(J.T @ J) * scale


def _tip_in_camera(prob: _Problem, x: np.ndarray, arm: str, Q: np.ndarray) -> np.ndarray:
    """Corrected tips (n, 3), camera frame, at joints ``Q`` (n, 6) reached with every played
    joint's last motion positive (one of its two states; the other has the same spread)."""
    X, offs = prob.unpack(x)
    dq, rcm, h = offs[arm]
    model = prob.models[arm]
    tips = np.array([corrected_tip(model, dq - h, rcm, q)[:3, 3] for q in Q])
    return (tips - X[:3, 3]) @ X[:3, :3]


def expected_tip_sd(
    prob: _Problem, x: np.ndarray, cov: np.ndarray, arm: str, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations (m) of the corrected tip as the camera sees it, at joints ``Q``
    (n, 6): 3D (sqrt of the trace) and along the world vertical, each (n,). Derivatives by
    central differences of the model (step 1e-6 in each parameter's unit)."""
    n = len(Q)
    G = np.zeros((n, 3, prob.n))
    h = 1e-6
    for k in range(prob.n):
        dx = np.zeros(prob.n)
        dx[k] = h
        G[:, :, k] = (_tip_in_camera(prob, x + dx, arm, Q) - _tip_in_camera(prob, x - dx, arm, Q)) / (2 * h)
    C = np.einsum("nik,kl,njl->nij", G, cov, G)
    X, _ = prob.unpack(x)
    up = X[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world vertical in the camera frame
    return np.sqrt(np.trace(C, axis1=1, axis2=2)), np.sqrt(np.einsum("i,nij,j->n", up, C, up))


def _result(
    prob: _Problem,
    sol: OptimizeResult,
    views: list[ArmView],
    keep: list[int],
    dropped: list[int],
    check_joints: Mapping[str, np.ndarray] | None,
) -> JointCalibration:
    cov = _covariance(prob, sol)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    X, offs = prob.unpack(sol.x)
    res = prob.centre_residuals(sol.x)
    arms = {}
    for a in prob.arms:
        idx = [i for i, v in enumerate(prob.views) if v.arm == a]
        r = np.concatenate([res[i] for i in idx])
        s = sd[prob.slices[a]]
        k = int(prob.mask.sum())
        dq_sd, h_sd = np.zeros(6), np.zeros(6)
        dq_sd[prob.mask] = s[:k]
        if prob.play[a]:
            h_sd[list(PLAY_JOINTS)] = s[k + 3 :]
        Q = (
            np.asarray(check_joints[a], float)
            if check_joints and a in check_joints
            else np.array([prob.views[i].joints for i in idx])
        )
        tip, vert = expected_tip_sd(prob, sol.x, cov, a, Q)
        dq, rcm, h = offs[a]
        T_rcm = prob.models[a].T_world_rcm.copy()
        T_rcm[:3, 3] += rcm
        arms[a] = ArmCalibration(
            a,
            dq,
            rcm,
            T_rcm,
            dq_sd,
            s[k : k + 3],
            len(idx),
            len(r),
            float(np.sqrt(np.mean(r**2))),
            float(np.max(np.linalg.norm(r, axis=1))),
            (float(np.median(tip)), float(np.max(tip))),
            (float(np.median(vert)), float(np.max(vert))),
            tuple(i for i in dropped if views[i].arm == a),
            h,
            h_sd,
        )
    all_r = np.concatenate(res)
    return JointCalibration(
        X, arms, float(np.sqrt(np.mean(all_r**2))), prob.plane is not None, sd[:6], int(sol.nfev), float(sol.cost), cov
    )


@dataclass(frozen=True)
class PlausibilityLimits:
    """When a calibration is rejected (see :func:`plausibility_problems`).

    Attributes
    ----------
    max_rms : m, RMS of the centre residuals per coordinate. The centres are measured to
        0.05-0.15 mm per axis (:data:`CENTRE_SD`) and the cable backlash the model leaves out
        moves a target by up to ~0.1 mm, so a good fit leaves at most ~0.18 mm (0.16 mm
        measured with profile ``harsh``); twice 0.15 mm means the model does not explain the
        views (a target built or mounted 1.5 mm off its layout already leaves 0.36 mm, and
        would put the tip 0.5 mm off; an arm that had not settled; a sphere taken for another).
    max_tip_sd_vertical : m, the largest expected vertical tip standard deviation at the
        check joints: the caller derives it from its tolerance (e.g. a third of the grasp's
        0.77 mm, so that 3 sigma stays within it).
    max_offset_sigmas : an offset beyond this many prior standard deviations is not an
        encoder or set-up error of a working arm (a wrong solution or a wrong model).
    """

    max_rms: float = 2.0 * 1.5e-4
    max_tip_sd_vertical: float = 0.77e-3 / 3
    max_offset_sigmas: float = 4.0


def plausibility_problems(
    cal: JointCalibration, prior: OffsetPrior | None = None, limits: PlausibilityLimits | None = None
) -> list[str]:
    """Reasons, one sentence each, to reject ``cal`` (empty when it is plausible)."""
    prior, limits = prior or OffsetPrior(), limits or PlausibilityLimits()
    out = []
    for a, c in cal.arms.items():
        if c.rms > limits.max_rms:
            out.append(
                f"{a}: the sphere centres are {c.rms * 1e3:.2f} mm (RMS per coordinate) off the calibrated model, "
                f"more than the {limits.max_rms * 1e3:.2f} mm the camera's noise explains."
            )
        if c.tip_sd_vertical[1] > limits.max_tip_sd_vertical:
            out.append(
                f"{a}: the views fix the tip height only to {c.tip_sd_vertical[1] * 1e3:.2f} mm (1 sd), "
                f"more than the {limits.max_tip_sd_vertical * 1e3:.2f} mm allowed."
            )
        ratio = np.abs(c.joint_offsets) / np.asarray(prior.joint_sd)
        if np.any(ratio > limits.max_offset_sigmas):
            j = int(np.argmax(ratio))
            out.append(
                f"{a}: the {JOINT_LABELS[j]} offset came out at {ratio[j]:.1f} prior standard deviations, "
                f"beyond the {limits.max_offset_sigmas:g} a working arm's encoders allow."
            )
        if np.linalg.norm(c.rcm_offset) / prior.rcm_sd > limits.max_offset_sigmas:
            out.append(
                f"{a}: the remote centre moved {np.linalg.norm(c.rcm_offset) * 1e3:.1f} mm, beyond "
                f"{limits.max_offset_sigmas:g} prior standard deviations ({prior.rcm_sd * 1e3:.0f} mm)."
            )
    return out


__all__ = [
    "ArmCalibration",
    "ArmModel",
    "ArmView",
    "BoardPlane",
    "CENTRE_SD",
    "CalibrationRejected",
    "JOINT_LABELS",
    "JointCalibration",
    "OffsetPrior",
    "PLANE_SD",
    "PLAY_JOINTS",
    "PlausibilityLimits",
    "corrected_tip",
    "expected_tip_sd",
    "plausibility_problems",
    "solve_joint_calibration",
]

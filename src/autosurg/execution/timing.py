"""How fast an arm's motions run: its speed limits and its joint map turned into time laws
for the learned gestures and durations for the straight lines (:mod:`autosurg.motion.timing`).

The supervisor knows the arms only through :mod:`autosurg.interfaces`; the joint map comes
from the composition root (:mod:`.episode`: the simulated PSM's inverse kinematics), the way
the reach checks do. Without one, only the Cartesian bounds of the limits apply.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from autosurg.motion import SpeedLimits, TimeLaw, line_duration, time_law
from autosurg.world import InputError, Pose

#: T_world_tip samples (n, 4, 4) -> joint values (n, k); raises InputError for a pose out of reach.
JointMap = Callable[[np.ndarray], np.ndarray]


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Unit quaternion (4,) a fraction ``s`` of the way from ``q0`` to ``q1`` (same hemisphere)."""
    d = float(np.dot(q0, q1))
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(min(1.0, d))
    return (np.sin((1 - s) * th) * q0 + np.sin(s * th) * q1) / np.sin(th)


def line_samples(T0: np.ndarray, T1: np.ndarray, n: int = 11) -> np.ndarray:
    """Transforms (n, 4, 4) along the straight line and slerp from ``T0`` to ``T1``."""
    q0 = Pose.from_matrix(T0).quaternion
    q1 = Pose.from_matrix(T1).quaternion
    if float(np.dot(q0, q1)) < 0:
        q1 = -q1
    out = np.empty((n, 4, 4))
    for i, s in enumerate(np.linspace(0.0, 1.0, n)):
        out[i] = Pose((1 - s) * T0[:3, 3] + s * T1[:3, 3], slerp(q0, q1, s)).as_matrix()
    return out


@dataclass
class ArmTiming:
    """Time laws and line durations for one arm.

    Parameters
    ----------
    limits : SpeedLimits (its ``joint_speed`` in the units of the joint map)
    joints : optional JointMap of the arm (world-frame tool-tip poses -> joints)
    samples : about how many path samples a law is computed from
    """

    limits: SpeedLimits
    joints: JointMap | None = None
    samples: int = 100

    def _joints(self, Ts: np.ndarray) -> np.ndarray | None:
        if self.joints is None or self.limits.joint_speed is None:
            return None
        try:
            return np.asarray(self.joints(Ts), dtype=float)
        except InputError:
            # a sample out of reach: the servo refuses that pose when it is reached (the
            # motion then fails as refused); the Cartesian bounds still time the motion
            return None

    def law(self, u: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, rate0: float | None = None) -> TimeLaw:
        """Time law of a predicted path: normalised times (n,), positions (n, 3) and
        quaternions (n, 4), world frame; ``rate0`` the motion's current rate (None at rest).

        The Cartesian bounds are taken on every sample (a sharp turn past an obstacle is a
        few samples long); the joints, which cost an inverse kinematics each, on about
        ``samples`` of them, interpolated in between."""
        u = np.asarray(u, dtype=float)
        if u.size < 2:
            return TimeLaw(u[:1], np.full(1, self.limits.max_rate), self.limits.max_rate)
        k = max(1, int(np.ceil((len(u) - 1) / self.samples)))
        idx = np.unique(np.r_[np.arange(0, len(u), k), len(u) - 1])
        x, q = positions[idx], quaternions[idx]
        joints = self._joints(np.array([Pose(x[i], q[i]).as_matrix() for i in range(idx.size)]))
        if joints is not None:
            joints = np.column_stack([np.interp(u, u[idx], joints[:, j]) for j in range(joints.shape[1])])
        return time_law(u, positions, quaternions, self.limits, joints, rate0)

    def line_duration(self, T0: np.ndarray, T1: np.ndarray) -> float:
        """Duration (s) of a minimum-jerk line from ``T0`` to ``T1`` (4, 4) within the limits."""
        Ts = line_samples(T0, T1)
        q = np.array([Pose.from_matrix(T).quaternion for T in Ts])
        q[np.sum(q * q[:1], axis=1) < 0] *= -1
        return line_duration(Ts[:, :3, 3], q, self.limits, self._joints(Ts))


__all__ = ["ArmTiming", "JointMap", "line_samples", "slerp"]

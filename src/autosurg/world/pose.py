"""Rigid poses: a position and a unit quaternion (w, x, y, z).

Conventions, once for the whole code base: SI units (metres), quaternions as numpy arrays
``(w, x, y, z)`` with unit norm (MuJoCo's order; convert at the boundary for scipy/ROS,
which use ``(x, y, z, w)``). A transform named ``T_a_b`` maps coordinates in frame ``b``
to frame ``a``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_UNIT_TOL = 1e-6


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion.

    Parameters
    ----------
    q : array, shape (4,), (w, x, y, z), unit norm

    Returns
    -------
    R : array, shape (3, 3)
    """
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with w >= 0 of a rotation matrix, shape (3, 3).

    Shepperd's method: pick the largest diagonal term so the square root is well conditioned.
    """
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    diag = np.array([tr, R[0, 0], R[1, 1], R[2, 2]])
    k = int(np.argmax(diag))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


@dataclass(frozen=True)
class Pose:
    """A pose in some frame (the owner names the frame).

    Attributes
    ----------
    position : array, shape (3,), metres
    quaternion : array, shape (4,), (w, x, y, z), unit norm
    """

    position: np.ndarray
    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float).reshape(-1)
        q = np.asarray(self.quaternion, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"Expected a finite position of shape (3,), got {self.position!r}.")
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            raise ValueError(f"Expected a finite quaternion of shape (4,), got {self.quaternion!r}.")
        n = np.linalg.norm(q)
        if abs(n - 1.0) > _UNIT_TOL:
            raise ValueError(f"Expected a unit quaternion (w, x, y, z), got norm {n:.6g}.")
        p.flags.writeable = False
        q.flags.writeable = False
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quaternion", q)

    @classmethod
    def from_matrix(cls, T: np.ndarray) -> Pose:
        """Pose of a homogeneous transform, shape (4, 4)."""
        T = np.asarray(T, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"Expected a (4, 4) transform, got shape {T.shape}.")
        return cls(T[:3, 3].copy(), matrix_to_quaternion(T[:3, :3]))

    def as_matrix(self) -> np.ndarray:
        """Homogeneous transform, shape (4, 4)."""
        T = np.eye(4)
        T[:3, :3] = quaternion_to_matrix(self.quaternion)
        T[:3, 3] = self.position
        return T

"""Rigid poses: a position and a unit quaternion (w, x, y, z).

Conventions, once for the whole code base: SI units (metres), quaternions as numpy arrays
``(w, x, y, z)`` with unit norm (MuJoCo's order; convert at the boundary for scipy/ROS,
which use ``(x, y, z, w)``; conversions live in :mod:`.rotations`). A transform named ``T_a_b`` maps coordinates in frame ``b``
to frame ``a``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .rotations import matrix_to_quaternion, quaternion_to_matrix

_UNIT_TOL = 1e-6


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

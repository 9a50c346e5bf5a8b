"""Quaternions and rotation matrices: the one place the code base converts between them.

Our quaternions are arrays ``(w, x, y, z)`` (MuJoCo's order); rotation vectors are axis * angle
(rad), shape (..., 3). Conversions go through :class:`scipy.spatial.transform.Rotation`, whose
quaternions are ``(x, y, z, w)``: :func:`to_scipy` and :func:`from_scipy` are the only places the
order changes. Our own arithmetic is kept where SciPy's does not serve:

* :func:`quat_mul` / :func:`quat_conj`: the DMP integrates quaternions, so the sign of a product
  matters (a sequence must stay in one hemisphere); SciPy composes rotations, not quaternions;
* the numba kernels of :mod:`autosurg.motion._kernels` (``_log_err``, ``_exp_mul``) inline the
  same formulas in their hot loop; ``tests/test_world_rotations.py`` checks them against SciPy.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import InputError

#: Quaternions whose norm is further than this from 1 are refused rather than renormalised.
UNIT_TOLERANCE = 1e-2


def to_scipy(q: np.ndarray) -> Rotation:
    """SciPy rotation(s) of quaternions (..., 4), ours (w, x, y, z); SciPy normalises them."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])


def from_scipy(r: Rotation) -> np.ndarray:
    """Quaternions (..., 4), (w, x, y, z), of SciPy rotation(s), with the sign SciPy stores."""
    return np.asarray(r.as_quat())[..., [3, 0, 1, 2]]


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q``; shapes (..., 4) broadcast; the sign is the algebraic one."""
    pw, px, py, pz = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


_CONJ = (1.0, -1.0, -1.0, -1.0)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion), shape (..., 4)."""
    return np.asarray(q, dtype=float) * _CONJ


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``2 log(q)`` of quaternions, shape (..., 4) -> (..., 3); angle in [0, π]
    (the shortest rotation: ``q`` and ``−q`` give the same vector)."""
    return np.asarray(to_scipy(q).as_rotvec())


def quat_exp(r: np.ndarray) -> np.ndarray:
    """Unit quaternion ``exp(r / 2)`` of rotation vectors ``r``, shape (..., 3) -> (..., 4);
    ``w = cos(|r| / 2)`` (negative beyond π: the sign is kept, as integration needs)."""
    return from_scipy(Rotation.from_rotvec(np.asarray(r, dtype=float)))


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions, shape (..., 4), (w, x, y, z) -> (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    if q.shape == (4,):  # one pose per control cycle and arm: SciPy's call costs 20x the formula
        return _matrix_of_quaternion(*q.tolist())
    return np.asarray(to_scipy(q).as_matrix())


def _matrix_of_quaternion(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix (3, 3) of the quaternion (w, x, y, z), normalised first (as SciPy does)."""
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


def _quaternion_of_rotation(R: list[list[float]]) -> np.ndarray | None:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix given as nested lists, or
    None when the matrix is not orthonormal with det +1 to 1e-12 (it then needs the SVD
    projection). The branch on the largest of the diagonal and the trace is Shepperd's
    (J. Guidance 1978), the one SciPy's ``from_matrix`` takes."""
    (a, b, c), (d, e, f), (g, h, i) = R
    # R R^T = I and det R = 1, to rounding
    for u, v, want in (
        ((a, b, c), (a, b, c), 1.0),
        ((d, e, f), (d, e, f), 1.0),
        ((g, h, i), (g, h, i), 1.0),
        ((a, b, c), (d, e, f), 0.0),
        ((a, b, c), (g, h, i), 0.0),
        ((d, e, f), (g, h, i), 0.0),
    ):
        if abs(u[0] * v[0] + u[1] * v[1] + u[2] * v[2] - want) > 1e-12:
            return None
    if a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) <= 0.0:
        return None
    tr = a + e + i
    m = max(a, e, i, tr)
    if m == tr:
        w, x, y, z = 1.0 + tr, h - f, c - g, d - b
    elif m == a:
        w, x, y, z = h - f, 1.0 - tr + 2.0 * a, d + b, g + c
    elif m == e:
        w, x, y, z = c - g, b + d, 1.0 - tr + 2.0 * e, h + f
    else:
        w, x, y, z = d - b, c + g, f + h, 1.0 - tr + 2.0 * i
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return np.array([w / n, x / n, y / n, z / n])


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) with w >= 0 of rotation matrices, shape (..., 3, 3) -> (..., 4).

    A matrix that is not quite orthonormal (e.g. read from a text log) is first projected onto
    SO(3) by SVD (the nearest rotation in the Frobenius norm).
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"Expected rotation matrices of shape (..., 3, 3), got shape {R.shape}.")
    if R.shape == (3, 3) and np.all(np.isfinite(R)):
        q = _quaternion_of_rotation(R.tolist())  # a rotation already: no projection needed
        if q is not None:
            return q
    U, _, Vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    q = from_scipy(Rotation.from_matrix(U @ Vt))
    return np.where(q[..., :1] < 0, -q, q)


def check_quaternions(q: np.ndarray, what: str) -> np.ndarray:
    """Validate quaternions (..., 4): finite, norm within :data:`UNIT_TOLERANCE` of 1; return them normalised.

    Raises
    ------
    InputError
        naming ``what`` and the problem.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise InputError(f"{what}: expected quaternions (w, x, y, z) of shape (..., 4), got shape {q.shape}.")
    if not np.all(np.isfinite(q)):
        raise InputError(f"{what}: quaternions contain NaN or infinite values.")
    n = np.linalg.norm(q, axis=-1)
    bad = np.abs(n - 1.0) > UNIT_TOLERANCE
    if np.any(bad):
        raise InputError(
            f"{what}: expected unit quaternions (w, x, y, z), got norm {float(n[bad].flat[0]):.4g} "
            f"(tolerance {UNIT_TOLERANCE})."
        )
    return q / n[..., None]


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flip signs along a quaternion sequence (n, 4) so consecutive samples are in the same hemisphere."""
    q = np.array(q, dtype=float)
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    return q * flips[:, None]

"""Quaternion algebra and the rotations used by roto-dilatation invariance.

Quaternions are arrays ``(w, x, y, z)``; rotation vectors are axis * angle (rad), shape (3,).
Functions here are pure and vectorised where it costs nothing; the hot loops live in
:mod:`autosurg.motion._kernels`.
"""

from __future__ import annotations

import numpy as np

from autosurg.world import InputError

#: Below this norm a displacement ``g - x0`` counts as zero (m, or normalised units).
ZERO_LENGTH = 1e-9
#: Quaternions whose norm is further than this from 1 are refused rather than renormalised.
UNIT_TOLERANCE = 1e-2


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q``; shapes (..., 4) broadcast."""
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


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion), shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``2 log(q)`` of unit quaternions, shape (..., 4) -> (..., 3).

    The sign of ``q`` is chosen so that the angle is in [0, π] (shortest rotation).
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    w = np.clip(q[..., 0], -1.0, 1.0)
    v = q[..., 1:]
    n = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(n, w)
    # angle / sin(angle/2) -> 2 as n -> 0
    scale = np.where(n > 1e-12, angle / np.where(n > 1e-12, n, 1.0), 2.0)
    return v * scale[..., None]


def quat_exp(r: np.ndarray) -> np.ndarray:
    """Unit quaternion of rotation vectors ``r`` (axis * angle), shape (..., 3) -> (..., 4)."""
    r = np.asarray(r, dtype=float)
    half = 0.5 * np.linalg.norm(r, axis=-1)
    sinc = np.where(half > 1e-12, np.sin(half) / np.where(half > 1e-12, half, 1.0), 1.0)
    return np.concatenate([np.cos(half)[..., None], 0.5 * sinc[..., None] * r], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions, shape (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w >= 0) of rotation matrices, shape (..., 3, 3) -> (..., 4).

    Non-orthonormal input (e.g. a rotation read from a text log) is projected onto SO(3) by SVD.
    """
    R = np.asarray(R, dtype=float)
    U, _, Vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    R = U @ Vt
    tr = np.trace(R, axis1=-2, axis2=-1)
    # Shepperd: four candidate forms, pick the best conditioned one per matrix.
    cand = np.stack(
        [
            np.stack(
                [1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
            ),
            np.stack(
                [
                    R[..., 2, 1] - R[..., 1, 2],
                    1 + 2 * R[..., 0, 0] - tr,
                    R[..., 0, 1] + R[..., 1, 0],
                    R[..., 0, 2] + R[..., 2, 0],
                ],
                -1,
            ),
            np.stack(
                [
                    R[..., 0, 2] - R[..., 2, 0],
                    R[..., 0, 1] + R[..., 1, 0],
                    1 + 2 * R[..., 1, 1] - tr,
                    R[..., 1, 2] + R[..., 2, 1],
                ],
                -1,
            ),
            np.stack(
                [
                    R[..., 1, 0] - R[..., 0, 1],
                    R[..., 0, 2] + R[..., 2, 0],
                    R[..., 1, 2] + R[..., 2, 1],
                    1 + 2 * R[..., 2, 2] - tr,
                ],
                -1,
            ),
        ],
        axis=-2,
    )
    diag = np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1)
    k = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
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


def minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation of least angle taking direction ``a`` onto direction ``b`` (any dimension d >= 2).

    It turns in the plane spanned by ``a`` and ``b`` (in 3-D: about ``a × b``) and leaves the
    orthogonal complement fixed. Antiparallel input turns by π in the plane of ``a`` and the
    coordinate axis least aligned with it. Rodrigues' formula in d dimensions:
    ``R = I + W + W² / (1 + c)``, ``W = b aᵀ − a bᵀ``, ``c = a · b`` (a, b unit).

    Parameters
    ----------
    a, b : array, shape (d,), non-zero

    Returns
    -------
    R : array, shape (d, d), orthogonal with det +1, ``R a/|a| = b/|b|``
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    d = a.shape[0]
    if na < ZERO_LENGTH or nb < ZERO_LENGTH:
        raise InputError("minimal_rotation: both directions must be non-zero.")
    a, b = a / na, b / nb
    c = float(a @ b)
    eye = np.eye(d)
    if c < -1.0 + 1e-10:
        # antiparallel: π about any axis orthogonal to a (rotation in the plane (a, u))
        e = np.zeros(d)
        e[int(np.argmin(np.abs(a)))] = 1.0
        u = e - (e @ a) * a
        u /= np.linalg.norm(u)
        return eye - 2.0 * np.outer(a, a) - 2.0 * np.outer(u, u)
    W = np.outer(b, a) - np.outer(a, b)
    return eye + W + (W @ W) / (1.0 + c)


def _frame(direction: np.ndarray, up: np.ndarray) -> np.ndarray | None:
    e1 = direction / np.linalg.norm(direction)
    e2 = up - (up @ e1) * e1
    n2 = np.linalg.norm(e2)
    if n2 < 1e-3:
        return None
    e2 = e2 / n2
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def upright_rotation(a: np.ndarray, b: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """Rotation taking direction ``a`` onto ``b`` that also keeps ``up`` as upright as possible (3-D).

    The frame (a, up projected orthogonal to a) is mapped onto the frame (b, up projected
    orthogonal to b), so a lift along world z in a demonstration stays a lift along z when the
    gesture is replayed towards another goal (the minimal rotation would tilt it). When ``a`` or
    ``b`` is within ~0.06° of ``up`` the projection is undefined and the minimal rotation is used.

    Returns
    -------
    R : array, shape (3, 3)
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != (3,) or b.shape != (3,):
        raise InputError(f"upright_rotation: expected 3-D directions, got shapes {a.shape} and {b.shape}.")
    if np.linalg.norm(a) < ZERO_LENGTH or np.linalg.norm(b) < ZERO_LENGTH:
        raise InputError("upright_rotation: both directions must be non-zero.")
    up = np.asarray(up, dtype=float)
    Fa, Fb = _frame(a, up), _frame(b, up)
    if Fa is None or Fb is None:
        return minimal_rotation(a, b)
    return Fb @ Fa.T


ROTATIONS = {"minimal": minimal_rotation, "upright": upright_rotation}


def roto_dilatation(learned: np.ndarray, new: np.ndarray, rotation: str = "minimal") -> np.ndarray:
    """The matrix ``M = (|new| / |learned|) R`` mapping the learned displacement onto the new one.

    ``learned`` is ``ĝ − x̂0`` of the learned DMP, ``new`` is ``g − x0`` (shape (d,)).
    A zero ``new`` gives ``M = 0``: the forcing term vanishes and the DMP stays at ``x0``
    (there is no shape to scale onto a zero-length move).

    Returns
    -------
    M : array, shape (d, d)
    """
    learned = np.asarray(learned, dtype=float)
    new = np.asarray(new, dtype=float)
    n_new = float(np.linalg.norm(new))
    n_learned = float(np.linalg.norm(learned))
    if n_learned < ZERO_LENGTH:
        raise InputError("roto_dilatation: the learned displacement is zero.")
    if n_new < ZERO_LENGTH:
        return np.zeros((new.shape[0], new.shape[0]))
    if rotation not in ROTATIONS:
        raise InputError(f"rotation: expected one of {', '.join(ROTATIONS)}, got {rotation!r}.")
    if rotation == "upright" and new.shape[0] != 3:
        return (n_new / n_learned) * minimal_rotation(learned, new)
    return (n_new / n_learned) * ROTATIONS[rotation](learned, new)

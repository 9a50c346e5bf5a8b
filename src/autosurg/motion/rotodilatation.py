"""The rotations of roto-dilatation invariance: a displacement direction onto another (d dims).

Quaternions and rotation-matrix conversions are not here but in :mod:`autosurg.world.rotations`
(one place for the whole code base); the compiled versions of these functions live in
:mod:`autosurg.motion._kernels`.
"""

from __future__ import annotations

import numpy as np

from autosurg.world import InputError

#: Below this norm a displacement ``g - x0`` counts as zero (m, or normalised units).
ZERO_LENGTH = 1e-9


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


#: The default "up" of :func:`upright_rotation`: world z (a tuple, so no caller can change it).
WORLD_UP = (0.0, 0.0, 1.0)


def upright_rotation(
    a: np.ndarray, b: np.ndarray, up: np.ndarray | tuple[float, float, float] = WORLD_UP
) -> np.ndarray:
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

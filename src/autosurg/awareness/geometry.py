"""Geometric constants and small pure functions shared by the SA modules.

Frames: ``world`` (board centre, z up, board top at z = 0), metres. A tool-tip transform
``T_world_tip`` (4, 4) has z along the approach direction and x along the jaw hinge, as the
simulator and the dVRK tool frame define it. A ring's frame ``T_world_ring`` has its plane as
the xy plane (z = ring normal).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from autosurg.world.scene import PEG_HEIGHT, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

#: Jaw length beyond the wrist (DESIGN.md, dVRK large needle driver) (m).
JAW_LENGTH = 0.0102
#: Jaw angle at which the jaws touch a tube of radius r held at their tips (rad).
JAW_CONTACT_ANGLE = 2.0 * math.atan(RING_TUBE_RADIUS / JAW_LENGTH)
#: Horizontal distance of a ring centre from a peg axis below which the peg threads the
#: ring's hole (m). A threaded ring's centre lies within R - r - peg radius (3.5 mm) of the
#: axis; a ring lying on the board beside a peg, within R + r + peg radius (10.5 mm) only if
#: it overlapped the peg, which it cannot: nothing lies between, so the threshold sits in the
#: middle, at R, 3.5 mm from both (the margin the sensed centre may err by, ring against peg).
ON_PEG_RADIUS = RING_MAJOR_RADIUS


def unit(v: ArrayLike) -> np.ndarray:
    """``v / |v|`` for a non-zero vector."""
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError("Expected a non-zero vector.")
    return a / n


def ring_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An orthonormal basis ``(e1, e2, n)`` of a ring plane: e1 is world x projected on the
    plane (world y when x is normal to it)."""
    n = unit(normal)
    e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
    e1 = unit(e1)
    return e1, np.cross(n, e1), n


def ring_frame(centre: np.ndarray, normal: np.ndarray, yaw_from: np.ndarray | None = None) -> np.ndarray:
    """``T_world_ring`` (4, 4) with origin ``centre`` and z = ``normal``; its x axis is
    ``yaw_from`` projected on the plane when given (else world x projected)."""
    e1, e2, n = ring_basis(normal)
    if yaw_from is not None:
        x = np.asarray(yaw_from, float) - float(np.dot(yaw_from, n)) * n
        if np.linalg.norm(x) > 1e-6:
            e1 = unit(x)
            e2 = np.cross(n, e1)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([e1, e2, n])
    T[:3, 3] = centre
    return T


def core_point(centre: np.ndarray, normal: np.ndarray, angle: float) -> np.ndarray:
    """Point of the ring's core circle (radius R) at ``angle`` (rad, from e1 of :func:`ring_basis`)."""
    e1, e2, _ = ring_basis(normal)
    return np.asarray(centre, float) + RING_MAJOR_RADIUS * (math.cos(angle) * e1 + math.sin(angle) * e2)


def grasp_transform(centre: np.ndarray, normal: np.ndarray, angle: float) -> np.ndarray:
    """Tool-tip transform ``T_world_tip`` (4, 4) pinching the ring's tube at ``angle``:
    tip on the core circle, approach (tool z) along ``-normal`` (orthogonal to the ring
    plane), jaw hinge (tool x) along the circle's tangent, so tool y points radially out."""
    e1, e2, n = ring_basis(normal)
    radial = math.cos(angle) * e1 + math.sin(angle) * e2
    tangent = -math.sin(angle) * e1 + math.cos(angle) * e2
    z = -n
    T = np.eye(4)
    T[:3, :3] = np.column_stack([tangent, np.cross(z, tangent), z])
    T[:3, 3] = np.asarray(centre, float) + RING_MAJOR_RADIUS * radial
    return T


def core_circle_distance(point: np.ndarray, centre: np.ndarray, normal: np.ndarray) -> float:
    """Distance (m) from ``point`` (3,) to the ring's core circle."""
    n = unit(normal)
    d = np.asarray(point, float) - np.asarray(centre, float)
    h = float(d @ n)
    rho = float(np.linalg.norm(d - h * n))
    return math.hypot(rho - RING_MAJOR_RADIUS, h)


def ring_on_peg(centre: np.ndarray, pegs: dict[str, tuple[float, float]]) -> str | None:
    """The peg threaded through a ring whose centre is ``centre`` (3,): centre within
    :data:`ON_PEG_RADIUS` of the peg axis and below the peg top. None otherwise."""
    c = np.asarray(centre, float)
    if not -0.001 < c[2] < PEG_HEIGHT:
        return None
    return _peg_through_hole(c, pegs)


def _peg_through_hole(centre: np.ndarray, pegs: dict[str, tuple[float, float]]) -> str | None:
    """The peg whose axis passes within :data:`ON_PEG_RADIUS` of the centre (the closest)."""
    best, best_d = None, ON_PEG_RADIUS
    for name, xy in pegs.items():
        d = math.hypot(centre[0] - xy[0], centre[1] - xy[1])
        if d < best_d:
            best, best_d = name, d
    return best


def ring_lowest_point(centre: np.ndarray, normal: np.ndarray) -> float:
    """Height (m, world z) of a ring's lowest point: ``c_z - R sin(tilt) - r``, the tilt being
    the angle between the ring normal and world z."""
    n = unit(normal)
    return float(
        np.asarray(centre, float)[2] - RING_MAJOR_RADIUS * math.sqrt(max(0.0, 1.0 - n[2] ** 2)) - RING_TUBE_RADIUS
    )


def ring_threaded(centre: np.ndarray, normal: np.ndarray, pegs: dict[str, tuple[float, float]]) -> str | None:
    """The peg still threaded through a ring that may be lifted (a held ring during
    extraction): the centre within :data:`ON_PEG_RADIUS` of the peg axis and the ring's
    lowest point (:func:`ring_lowest_point`) below the peg top. None otherwise.

    A ring resting on the board around a peg is threaded by this rule and by
    :func:`ring_on_peg` alike; a lifted ring stays threaded until its lowest point clears the
    top, i.e. until the extraction lifted it off (which ends with the centre 8 mm above the
    top, :data:`autosurg.awareness.targets.EXTRACT_CLEARANCE`)."""
    c = np.asarray(centre, float)
    if c[2] < -0.001 or ring_lowest_point(c, normal) >= PEG_HEIGHT:
        return None
    return _peg_through_hole(c, pegs)


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Smallest distance (m) between segments [p0, p1] and [q0, q1] (each (3,))."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    if a < 1e-15 and e < 1e-15:
        return float(np.linalg.norm(r))
    if a < 1e-15:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e < 1e-15:
            t, s = 0.0, min(max(-c / a, 0.0), 1.0)
        else:
            b = float(d1 @ d2)
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-15 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return float(np.linalg.norm((p0 + s * d1) - (q0 + t * d2)))


__all__ = [
    "JAW_CONTACT_ANGLE",
    "JAW_LENGTH",
    "ON_PEG_RADIUS",
    "core_circle_distance",
    "core_point",
    "grasp_transform",
    "ring_basis",
    "ring_frame",
    "ring_lowest_point",
    "ring_on_peg",
    "ring_threaded",
    "segment_distance",
    "unit",
]

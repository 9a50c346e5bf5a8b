"""Target poses for the motion primitives (the paper's SA targets).

* Grasp: the ring point r maximising ``sqrt(sum_p |r - p|^2)`` over the pegs p (the point
  farthest from the pegs overall, so the jaws keep clear of them), snapped to the core
  circle; the approach is orthogonal to the ring plane (:func:`geometry.grasp_transform`).
* Peg: the held ring's centre above the peg axis at ``PEG_HEIGHT + clearance``, ring plane
  parallel to the base plane (the tool orthogonal to it), turned about its normal when the
  current heading is out of the arm's reach.
* Hand-over: the main arm holds the ring centred on the hand-over point with its grasp point
  on its own side; the free arm grasps the point of the ring opposite the main arm's.
* Extraction: the tool lifted along the peg axis until the ring clears the peg top.

Poses are ``T_world_tip`` (4, 4) transforms; ``T_tip_ring`` is the held ring's frame in the
tool frame, measured at the grasp.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from autosurg.world.scene import HANDOVER_POINT, PEG_HEIGHT, RING_MAJOR_RADIUS

from .geometry import grasp_transform, ring_basis, ring_frame, unit

#: Height of a placed ring's centre above the peg top before release (m).
PLACE_CLEARANCE = 0.006
#: Height of an extracted ring's centre above the peg top (m).
EXTRACT_CLEARANCE = 0.008
#: Candidate grasp angles sampled on the core circle when no ring points are given.
N_GRASP_CANDIDATES = 72
#: Headings of a placed ring tried about its normal when the current one is out of reach.
N_PLACE_HEADINGS = 8

Reach = Callable[[np.ndarray], bool]


def peg_score(points: np.ndarray, pegs_xy: np.ndarray) -> np.ndarray:
    """The paper's grasp criterion ``sqrt(sum_p |r - p|^2)`` per point.

    Parameters
    ----------
    points : (N, 3) candidate ring points, world frame
    pegs_xy : (M, 2) peg axis positions; distances are taken in the board plane (to the
        peg axis), which is the distance to the peg for any point below the peg top

    Returns
    -------
    (N,) scores, metres
    """
    d = points[:, None, :2] - np.asarray(pegs_xy, float)[None, :, :2]
    return np.sqrt(np.sum(d * d, axis=(1, 2)))


def grasp_candidates(
    centre: np.ndarray, normal: np.ndarray, pegs: dict[str, tuple[float, float]], points: np.ndarray | None = None
) -> list[float]:
    """Grasp angles on the core circle, best first by :func:`peg_score`.

    With observed ``points`` (N, 3) the score is evaluated at each observed point and the
    point's angle in the ring plane is used (so a partly occluded ring is grasped where it is
    seen); otherwise the core circle is sampled at :data:`N_GRASP_CANDIDATES` angles.
    """
    e1, e2, n = ring_basis(normal)
    c = np.asarray(centre, float)
    if points is not None and len(points) >= 8:
        rel = np.asarray(points, float) - c
        ang = np.arctan2(rel @ e2, rel @ e1)
    else:
        ang = np.linspace(-math.pi, math.pi, N_GRASP_CANDIDATES, endpoint=False)
    core = c[None] + RING_MAJOR_RADIUS * (np.cos(ang)[:, None] * e1[None] + np.sin(ang)[:, None] * e2[None])
    pegs_xy = np.array(list(pegs.values()), float) if pegs else np.zeros((1, 2))
    order = np.argsort(-peg_score(core, pegs_xy), kind="stable")
    out: list[float] = []
    for i in order:  # drop near-duplicates (observed points are dense)
        a = float(ang[i])
        if all(abs(math.remainder(a - b, 2 * math.pi)) > math.radians(4) for b in out):
            out.append(a)
    return out


def grasp_target(
    centre: np.ndarray,
    normal: np.ndarray,
    pegs: dict[str, tuple[float, float]],
    points: np.ndarray | None = None,
    reach: Reach | None = None,
) -> tuple[np.ndarray, float] | None:
    """The best reachable grasp: ``(T_world_tip, angle)`` or None when no candidate is reachable."""
    for a in grasp_candidates(centre, normal, pegs, points):
        T = grasp_transform(centre, normal, a)
        if reach is None or reach(T):
            return T, a
    return None


def tool_for_ring(T_world_ring: np.ndarray, T_tip_ring: np.ndarray) -> np.ndarray:
    """Tool-tip transform that puts a held ring at ``T_world_ring``."""
    return T_world_ring @ np.linalg.inv(T_tip_ring)


def peg_target(
    peg_xy: tuple[float, float],
    T_world_tip: np.ndarray,
    T_tip_ring: np.ndarray,
    clearance: float = PLACE_CLEARANCE,
    reach: Reach | None = None,
) -> np.ndarray:
    """Tool target placing the held ring centred above the peg, its plane parallel to the
    board (normal along world z), keeping the ring's current heading about z.

    A ring is symmetric about its normal, so with a ``reach`` check the heading may turn:
    the current heading first, then turns of 360/:data:`N_PLACE_HEADINGS` deg, smallest
    first, until the tool target is reachable (the current heading when none is)."""
    T_ring_now = T_world_tip @ T_tip_ring
    centre = np.array([peg_xy[0], peg_xy[1], PEG_HEIGHT + clearance])
    T_ring = ring_frame(centre, np.array([0.0, 0.0, 1.0]), yaw_from=T_ring_now[:3, 0])
    first = tool_for_ring(T_ring, T_tip_ring)
    if reach is None or reach(first):
        return first
    step = 2 * math.pi / N_PLACE_HEADINGS
    for k in sorted(range(1, N_PLACE_HEADINGS), key=lambda k: min(k, N_PLACE_HEADINGS - k)):
        c, s = math.cos(k * step), math.sin(k * step)
        turned = T_ring.copy()
        turned[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ T_ring[:3, :3]
        T = tool_for_ring(turned, T_tip_ring)
        if reach(T):
            return T
    return first


def extraction_target(
    T_world_tip: np.ndarray,
    T_tip_ring: np.ndarray,
    peg_axis: ArrayLike = (0.0, 0.0, 1.0),
    clearance: float = EXTRACT_CLEARANCE,
) -> np.ndarray:
    """Tool target lifting the held ring along the peg axis until its lowest point clears the
    peg top by ``clearance``: the tool translates by ``(PEG_HEIGHT + clearance - h) * axis``
    where h is the ring centre's height along the axis."""
    axis = unit(peg_axis)
    centre = (T_world_tip @ T_tip_ring)[:3, 3]
    lift = max(PEG_HEIGHT + clearance - float(centre @ axis), 0.0)
    T = T_world_tip.copy()
    T[:3, 3] = T[:3, 3] + lift * axis
    return T


def handover_targets(
    main_side: str, T_world_tip: np.ndarray, T_tip_ring: np.ndarray, point: tuple[float, float, float] = HANDOVER_POINT
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets of a hand-over at ``point``.

    The main arm (serving ``main_side``, "left" = x < 0) brings the ring's centre to
    ``point`` with its plane horizontal, turned so that the main arm's grasp point faces its
    own side; the free arm grasps the opposite point of the ring, approaching orthogonally
    to the ring plane.

    Returns
    -------
    T_main : main arm tool target (4, 4)
    T_free : free arm grasp target (4, 4)
    T_ring : where the ring will be (4, 4)
    """
    own = np.array([-1.0 if main_side == "left" else 1.0, 0.0, 0.0])
    # the grasp point lies at -R along the tool's radial axis from the centre... in ring coordinates
    grip_in_ring = np.linalg.inv(T_tip_ring)[:3, 3]
    grip_dir = grip_in_ring.copy()
    grip_dir[2] = 0.0
    grip_dir = unit(grip_dir) if np.linalg.norm(grip_dir) > 1e-6 else np.array([1.0, 0.0, 0.0])
    # ring yaw that maps the grip direction (ring frame) onto the arm's own side (world)
    yaw = math.atan2(own[1], own[0]) - math.atan2(grip_dir[1], grip_dir[0])
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    T_ring = np.eye(4)
    T_ring[:3, :3] = R
    T_ring[:3, 3] = point
    T_main = tool_for_ring(T_ring, T_tip_ring)
    angle_main = math.atan2(own[1], own[0])
    T_free = grasp_transform(np.asarray(point, float), np.array([0.0, 0.0, 1.0]), angle_main + math.pi)
    return T_main, T_free, T_ring


def opposite_grasp(T_world_ring: np.ndarray, T_world_main_tip: np.ndarray, turn: float = 0.0) -> np.ndarray:
    """Free-arm grasp of the point of the ring opposite the main arm's grasp point, from the
    ring's current pose (used to follow the ring online during a hand-over); ``turn`` (rad)
    moves it along the core circle (a retry's other grasp point)."""
    centre, normal = T_world_ring[:3, 3], T_world_ring[:3, 2]
    e1, e2, _ = ring_basis(normal)
    rel = T_world_main_tip[:3, 3] - centre
    a = math.atan2(float(rel @ e2), float(rel @ e1))
    return grasp_transform(centre, normal, a + math.pi + turn)


__all__ = [
    "EXTRACT_CLEARANCE",
    "PLACE_CLEARANCE",
    "extraction_target",
    "grasp_candidates",
    "grasp_target",
    "handover_targets",
    "opposite_grasp",
    "peg_score",
    "peg_target",
    "tool_for_ring",
]

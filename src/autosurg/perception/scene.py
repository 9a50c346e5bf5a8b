"""The static scene, estimated once: the base plane (RANSAC) and the pegs on it.

Pegs stand orthogonal to the base. A peg is found as a cluster of points between
``min_height`` and the peg height above the plane that is narrow in the plane and tall;
its axis is the centre of a known-radius circle fitted to its points projected on the plane
(side points on the circle, cap points inside it), which corrects the bias of the visible
half-cylinder's centroid towards the camera. Its colour is the majority colour class.

Two things a D435 does to a thin grey peg, both seen under the ``dvrk`` and ``harsh``
profiles (27 % of pegs missed under ``harsh`` before, nearly all grey ones): its depth
breaks into pieces along the peg (holes on a thin object), so the points are clustered with
the height shrunk by :data:`PEG_VERTICAL_SCALE` (a gap of up to 8 mm along a vertical peg
still links it, a gap of 2 mm across does not); and a white-balance tint lifts the grey's
saturation above the grey class's threshold (the pegs read (0.34, 0.36, 0.27): saturation
0.25), so a peg's unclassified points of low saturation count as grey.

Grey pegs are told apart by an index (``grey1`` .. ``grey4``, the vocabulary's form): given
an expected layout, each grey peg takes the name of the nearest expected grey peg
(optimal assignment); without one they are numbered in order of increasing x, then
decreasing y, which reproduces the default layout's names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, linear_sum_assignment

from autosurg.world import GREY_PEGS, RING_COLOURS
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

from .cloud import euclidean_clusters
from .colour import ColourThresholds, class_name, classify_colours, rgb_to_hsv
from .observations import BasePlane, PegObservation

#: Heights are multiplied by this before the pegs' points are clustered: a peg stands
#: orthogonal to the plane, so a hole in its depth along it (up to 4 x the cluster
#: tolerance, 8 mm) must not split it, while points 2 mm apart across the plane stay apart.
PEG_VERTICAL_SCALE = 0.25
#: A peg-shaped cluster whose median saturation is below this is grey, whatever its tint: the
#: ring colours' threshold (``ColourThresholds.min_saturation``, 0.4) less a margin for the
#: mixed pixels at a coloured peg's edge.
GREY_PEG_MAX_SATURATION = 0.3

#: Candidate planes scored per matrix product in :func:`ransac_plane_inliers` (memory: N x 64 floats).
_RANSAC_CHUNK = 64


def ransac_plane_inliers(points: np.ndarray, threshold: float, iterations: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of the inliers of the plane through 3 points with the most points within
    ``threshold`` (m), over ``iterations`` random triples drawn from ``rng`` (Fischler and
    Bolles 1981; the first best on ties).

    Open3D's ``segment_plane`` does the same job, but its result changes from call to call
    with the same seed and the same points (measured with Open3D 0.19, single-threaded too:
    two inlier sets in six calls; Open3D issue #7270), and so did the calibrated camera pose
    and the whole episode: campaigns could not be replayed. This one is reproducible.

    Parameters
    ----------
    points : (N, 3) float64, any frame
    threshold : inlier distance (same unit as ``points``)
    iterations : triples tried
    rng : seeded generator (the only source of randomness)

    Returns
    -------
    (K,) int indices into ``points``, ascending; empty when every triple was degenerate.
    """
    n = len(points)
    triples = rng.integers(0, n, size=(iterations, 3))
    p0, p1, p2 = points[triples[:, 0]], points[triples[:, 1]], points[triples[:, 2]]
    normals = np.cross(p1 - p0, p2 - p0)
    norms = np.linalg.norm(normals, axis=1)
    ok = norms > 1e-12  # collinear or repeated points span no plane
    normals = normals[ok] / norms[ok, None]
    if not len(normals):
        return np.zeros(0, dtype=int)
    offsets = -np.einsum("ij,ij->i", normals, p0[ok])
    best, best_count = 0, -1
    for start in range(0, len(normals), _RANSAC_CHUNK):
        stop = start + _RANSAC_CHUNK
        counts = (np.abs(points @ normals[start:stop].T + offsets[start:stop]) < threshold).sum(axis=0)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best, best_count = start + k, int(counts[k])
    return np.flatnonzero(np.abs(points @ normals[best] + offsets[best]) < threshold)


def fit_base_plane(
    points: np.ndarray,
    *,
    seed: int,
    threshold: float = 0.001,
    iterations: int = 300,
    up: np.ndarray | None = None,
    max_tilt_deg: float = 35.0,
    min_support: float = 0.25,
    max_offset: float | None = None,
) -> BasePlane | None:
    """RANSAC plane (:func:`ransac_plane_inliers`) refined by SVD on its inliers.

    The board stands on a table: where the camera sees more table than board (a camera aimed
    off the board's centre), the largest plane is the table's. So a plane parallel to the
    first, :data:`BOARD_ABOVE_TABLE` higher and supported by at least
    :data:`MIN_BOARD_SUPPORT` of the points, is the board instead.

    Parameters
    ----------
    points : (N, 3) subsampled cloud, world frame
    threshold : inlier distance, metres
    up : (3,) expected board normal (default world +z); planes tilted more than
        ``max_tilt_deg`` from it, or supported by fewer than ``min_support`` of the points,
        are not the board; nor, with ``max_offset`` (m), is one farther than that from the
        frame's origin (in the world frame the board's top centre).

    Returns
    -------
    BasePlane with the normal pointing along ``up``, or None when no board is found.
    """
    if len(points) < 50:
        return None
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    pts = np.asarray(points, dtype=np.float64)
    rng = np.random.default_rng(seed)
    first = _plane(pts, ransac_plane_inliers(pts, threshold, iterations, rng), up)
    if first is None or first.inliers < min_support * len(pts):
        return None
    h = first.height(pts)
    above = pts[(h > BOARD_ABOVE_TABLE[0]) & (h < BOARD_ABOVE_TABLE[1])]
    if len(above) >= MIN_BOARD_SUPPORT * len(pts):
        board = _plane(above, ransac_plane_inliers(above, threshold, iterations, rng), up)
        if (
            board is not None
            and board.inliers >= MIN_BOARD_SUPPORT * len(pts)
            and np.degrees(np.arccos(np.clip(board.normal @ first.normal, -1.0, 1.0))) < 3.0
        ):
            first = board
    if np.degrees(np.arccos(np.clip(first.normal @ up, -1.0, 1.0))) > max_tilt_deg:
        return None
    if max_offset is not None and abs(first.offset) > max_offset:
        return None
    return first


#: How far above the table (m) a plane parallel to it may be the board: the board's thickness
#: (10 mm here; a few mm to a few cm for training boards), not a ring (3 mm) lying on it.
BOARD_ABOVE_TABLE = (0.004, 0.05)
#: The smallest share of a frame's points on the board plane for it to be taken over a
#: larger plane under it.
MIN_BOARD_SUPPORT = 0.1


def _plane(points: np.ndarray, idx: np.ndarray, up: np.ndarray) -> BasePlane | None:
    """The plane (normal along ``up``) fitted by SVD to ``points[idx]`` (None without 3 points)."""
    if len(idx) < 3:
        return None
    inl = points[idx]
    centroid = inl.mean(axis=0)
    _, _, vt = np.linalg.svd(inl - centroid, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    if normal @ up < 0:
        normal = -normal
    offset = -float(normal @ centroid)
    rms = float(np.sqrt(np.mean((inl @ normal + offset) ** 2)))
    return BasePlane(normal, offset, len(idx), rms)


def board_visible(
    points: np.ndarray,
    plane: BasePlane,
    rng: np.random.Generator,
    *,
    band: float = 0.0015,
    min_support: float = 0.15,
    samples: int = 2000,
) -> bool:
    """Cheap per-frame check that the known base plane is still what the camera sees."""
    if len(points) == 0:
        return False
    sub = points[rng.integers(0, len(points), size=min(samples, len(points)))]
    return bool(np.mean(np.abs(plane.height(sub)) < band) >= min_support)


def plane_basis(plane: BasePlane) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Origin (3,) (foot of the world origin on the plane) and in-plane unit axes (3,), (3,).

    The first axis is world x projected on the plane, so plane coordinates match world
    (x, y) for a level board.
    """
    n = plane.normal
    origin = -plane.offset * n
    ex = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(ex) < 1e-6:
        ex = np.array([0.0, 1.0, 0.0]) - n[1] * n
    ex /= np.linalg.norm(ex)
    return origin, ex, np.cross(n, ex)


def detect_pegs(
    points: np.ndarray,
    colours: np.ndarray,
    plane: BasePlane,
    thresholds: ColourThresholds,
    *,
    expected: dict[str, tuple[float, float]] | None = None,
    peg_radius: float = PEG_RADIUS,
    peg_height: float = PEG_HEIGHT,
    min_height: float = 0.006,
    cluster_tolerance: float = 0.002,
    min_points: int = 15,
) -> dict[str, PegObservation]:
    """Named pegs (:func:`name_pegs`) of :func:`peg_candidates` (same arguments); ``expected``
    (peg name -> (x, y)) only names the grey pegs."""
    found = peg_candidates(
        points,
        colours,
        plane,
        thresholds,
        peg_radius=peg_radius,
        peg_height=peg_height,
        min_height=min_height,
        cluster_tolerance=cluster_tolerance,
        min_points=min_points,
    )
    return name_pegs(found, plane, expected)


def peg_candidates(
    points: np.ndarray,
    colours: np.ndarray,
    plane: BasePlane,
    thresholds: ColourThresholds,
    *,
    peg_radius: float = PEG_RADIUS,
    peg_height: float = PEG_HEIGHT,
    min_height: float = 0.006,
    cluster_tolerance: float = 0.002,
    min_points: int = 15,
) -> list[PegCandidate]:
    """Pegs in a subsampled cloud (N, 3) with colours (N, 3), world frame.

    Points between ``min_height`` (above any ring lying on the base) and ``peg_height`` + 3 mm
    are clustered in 3-D; a cluster is a peg when it fits in a disc of about the peg's
    radius and spans at least a third of the peg height.

    Returns
    -------
    list of :class:`PegCandidate` (unnamed; ``source`` ``depth``).
    """
    h = plane.height(points)
    band = (h > min_height) & (h < peg_height + 0.003)
    pts, cols, hb = points[band], colours[band], h[band]
    origin, ex, ey = plane_basis(plane)
    uv_all = np.stack([(pts - origin) @ ex, (pts - origin) @ ey], axis=1)
    found: list[PegCandidate] = []
    for idx in euclidean_clusters(np.c_[uv_all, PEG_VERTICAL_SCALE * hb], cluster_tolerance, min_points):
        uv = uv_all[idx]
        span = hb[idx].max() - hb[idx].min()
        if span < peg_height / 3 or np.ptp(uv, axis=0).max() > 4 * peg_radius:
            continue
        top = hb[idx] > hb[idx].max() - 0.001
        sol = least_squares(_axis_residual, uv.mean(axis=0), args=(uv, top, peg_radius), method="lm", max_nfev=200)
        colour = _peg_colour(cols[idx], thresholds)
        if colour is None:
            continue
        foot = origin + sol.x[0] * ex + sol.x[1] * ey
        found.append(PegCandidate(colour, foot, float(hb[idx].max()), len(idx), float(np.sqrt(np.mean(sol.fun**2)))))
    return found


def _peg_colour(colours: np.ndarray, thresholds: ColourThresholds) -> str | None:
    """The majority colour class of a peg-shaped cluster's points (n, 3), its unclassified
    points below :data:`GREY_PEG_MAX_SATURATION` counted as grey (a tinted grey peg); None
    when fewer than 30 % of the points have a class (not a peg)."""
    labels = classify_colours(colours, thresholds)
    _, sat, val = rgb_to_hsv(colours)
    tinted = (labels < 0) & (sat < GREY_PEG_MAX_SATURATION) & (val >= thresholds.grey_value_range[0])
    labels = np.where(tinted, len(RING_COLOURS), labels)
    labels = labels[labels >= 0]
    if len(labels) < 0.3 * len(colours):
        return None
    return class_name(int(np.bincount(labels).argmax()))


def _axis_residual(c: np.ndarray, uv: np.ndarray, top: np.ndarray, radius: float) -> np.ndarray:
    """Residuals (n,) of a peg axis at ``c`` (2,) for points ``uv`` (n, 2) in the plane, ``top``
    (n,) marking cap points: side points lie on the circle, cap points anywhere inside it."""
    rho = np.linalg.norm(uv - c, axis=1)
    return np.where(top, np.maximum(rho - radius, 0.0), rho - radius)


@dataclass(frozen=True)
class PegCandidate:
    """A peg found by one detector, before naming: colour class, foot (3,) on the base plane
    (world frame, m), height above the plane (m), support (points or pixels), fit RMS (m) and
    which measurement found it (``depth`` or ``colour``)."""

    colour: str
    foot: np.ndarray
    height: float
    support: int
    rms: float
    source: str = "depth"


def name_pegs(
    found: list[PegCandidate], plane: BasePlane, expected: dict[str, tuple[float, float]] | None = None
) -> dict[str, PegObservation]:
    """Name the candidates: one peg per colour (the best supported), grey pegs ``grey1``..
    after the nearest ``expected`` grey peg (or by x, then -y); coloured pegs first."""
    pegs: dict[str, PegObservation] = {}
    for colour in RING_COLOURS:
        mine = sorted((f for f in found if f.colour == colour), key=lambda f: -f.support)
        if mine:  # two pegs of one colour cannot both be the colour's peg: keep the better supported
            f = mine[0]
            pegs[colour] = PegObservation(
                colour, colour, f.foot, plane.normal.copy(), f.height, f.support, f.rms, f.source
            )
    greys = [f for f in found if f.colour == "grey"][: len(GREY_PEGS)]
    for name, f in zip(_grey_names(greys, expected), greys, strict=True):
        pegs[name] = PegObservation(name, "grey", f.foot, plane.normal.copy(), f.height, f.support, f.rms, f.source)
    return dict(sorted(pegs.items(), key=lambda kv: (kv[0].startswith("grey"), kv[0])))


def _grey_names(greys: list[PegCandidate], expected: dict[str, tuple[float, float]] | None) -> list[str]:
    xy = np.array([f.foot[:2] for f in greys]).reshape(-1, 2)
    exp = {k: v for k, v in (expected or {}).items() if k in GREY_PEGS}
    if exp and len(greys):
        names = list(exp)
        cost = np.linalg.norm(xy[:, None, :] - np.array([exp[k] for k in names])[None, :, :], axis=2)
        rows, cols = linear_sum_assignment(cost)
        out = [""] * len(greys)
        for r, c in zip(rows, cols, strict=True):
            out[r] = names[c]
        spare = iter(n for n in GREY_PEGS if n not in set(out))
        return [o or next(spare) for o in out]
    order = sorted(range(len(greys)), key=lambda i: (round(xy[i, 0], 3), -xy[i, 1]))
    out = [""] * len(greys)
    for rank, i in enumerate(order):
        out[i] = GREY_PEGS[rank]
    return out

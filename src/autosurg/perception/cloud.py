"""Point-cloud checks, subsampling and Euclidean clustering (Open3D, NumPy, SciPy).

Frames: clouds are in the ``world`` frame as :meth:`autosurg.interfaces.DepthCamera.point_cloud`
delivers them (metres; colours RGB in [0, 1]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .observations import (
    STATUS_BAD_SHAPE,
    STATUS_EMPTY,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_OUT_OF_RANGE,
    STATUS_TOO_LARGE,
)

#: More points than a 1280x720 depth image plus margin: no supported camera sends this many.
MAX_POINTS = 2_000_000
#: Coordinates beyond this (metres) from the world origin cannot be the workspace.
MAX_COORDINATE = 5.0
#: Fraction of NaN/inf points above which a frame is refused rather than cleaned.
MAX_NON_FINITE_FRACTION = 0.5


@dataclass(frozen=True)
class CloudCheck:
    """Outcome of :func:`check_cloud`: a status, a sentence, and the cleaned arrays when usable."""

    status: str
    message: str
    points: np.ndarray | None = None
    colours: np.ndarray | None = None
    dropped_non_finite: int = 0


def check_cloud(points: object, colours: object) -> CloudCheck:
    """Validate a cloud: shapes, size, finiteness, plausible ranges.

    NaN/inf points are dropped (a depth camera may mark missing returns so) unless more than
    :data:`MAX_NON_FINITE_FRACTION` of the frame is non-finite, which is refused.

    Returns
    -------
    CloudCheck with status ``ok`` and float ``points`` (N, 3), ``colours`` (N, 3), or a
    refusal status (``empty``, ``bad_shape``, ``too_large``, ``non_finite``, ``out_of_range``).
    """
    try:
        p = np.asarray(points)
        c = np.asarray(colours)
    except Exception:  # noqa: BLE001 - any un-arrayable input is a bad shape
        return CloudCheck(STATUS_BAD_SHAPE, "The point cloud could not be read as arrays.")
    if p.dtype.kind not in "fiu" or c.dtype.kind not in "fiu":
        return CloudCheck(STATUS_BAD_SHAPE, f"Expected numeric points and colours, got dtypes {p.dtype} and {c.dtype}.")
    if p.ndim != 2 or p.shape[1:] != (3,) or c.shape != p.shape:
        if p.size == 0 and c.size == 0:
            return CloudCheck(STATUS_EMPTY, "The point cloud is empty.")
        return CloudCheck(
            STATUS_BAD_SHAPE, f"Expected points and colours of shape (N, 3), got {p.shape} and {c.shape}."
        )
    n = len(p)
    if n == 0:
        return CloudCheck(STATUS_EMPTY, "The point cloud is empty.")
    if n > MAX_POINTS:
        return CloudCheck(
            STATUS_TOO_LARGE,
            f"The point cloud has {n} points, more than the {MAX_POINTS} any supported camera delivers.",
        )
    # floats are used as given (a float64 -> float32 copy of a full frame costs ~1 ms)
    p = p if p.dtype.kind == "f" else p.astype(np.float64)
    c = c if c.dtype.kind == "f" else c.astype(np.float64)
    # a row sum is finite exactly when every entry is (NaN and inf propagate); faster than all(axis=1)
    finite = np.isfinite(p[:, 0] + p[:, 1] + p[:, 2]) & np.isfinite(c[:, 0] + c[:, 1] + c[:, 2])
    dropped = int(n - finite.sum())
    if dropped:
        if dropped > MAX_NON_FINITE_FRACTION * n:
            return CloudCheck(
                STATUS_NON_FINITE,
                f"{dropped} of {n} points are NaN or infinite; the frame is not usable.",
                dropped_non_finite=dropped,
            )
        p, c = p[finite], c[finite]
    extent = max(float(p.max()), -float(p.min()))
    if extent > MAX_COORDINATE:
        return CloudCheck(
            STATUS_OUT_OF_RANGE,
            f"Points lie up to {extent:.3g} m from the world origin, beyond the {MAX_COORDINATE} m workspace bound.",
            dropped_non_finite=dropped,
        )
    if c.min() < -1e-3 or c.max() > 1.0 + 1e-3:
        return CloudCheck(
            STATUS_OUT_OF_RANGE,
            f"Colours must be RGB in [0, 1], got values in [{float(c.min()):.3g}, {float(c.max()):.3g}].",
            dropped_non_finite=dropped,
        )
    return CloudCheck(STATUS_OK, "", p, c, dropped)


def voxel_subsample(points: np.ndarray, colours: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Open3D voxel-grid subsampling: one point (the mean) per occupied cube of side ``voxel``.

    Returns points (M, 3) and colours (M, 3), float64.
    """
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    pc.colors = o3d.utility.Vector3dVector(np.asarray(colours, dtype=np.float64))
    down = pc.voxel_down_sample(voxel)
    return np.asarray(down.points), np.asarray(down.colors)


def euclidean_clusters(points: np.ndarray, tolerance: float, min_size: int = 1) -> list[np.ndarray]:
    """Euclidean clustering: connected components of the graph linking points closer than ``tolerance``.

    Returns index arrays into ``points`` (N, 3), largest cluster first, clusters smaller than
    ``min_size`` left out.
    """
    n = len(points)
    if n == 0:
        return []
    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    order = np.argsort(labels, kind="stable")
    splits = np.flatnonzero(np.diff(labels[order])) + 1
    groups = [g for g in np.split(order, splits) if len(g) >= min_size]
    groups.sort(key=len, reverse=True)
    return groups

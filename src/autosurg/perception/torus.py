"""Torus fitting with known radii: vectorised RANSAC on 3-point circles, then least squares.

Notation: a torus of major radius ``R`` and tube radius ``r`` has centre ``c`` (3,) and unit
axis ``n`` (3,). For a point ``p``, with ``q = p - c``, height ``h = q . n`` and radial
distance ``rho = sqrt(|q|^2 - h^2)``, the signed distance to the surface is

    d(p) = sqrt((rho - R)^2 + h^2) - r.

A camera sees only the upper half of the tube, so a plane fitted to ring points sits about
``2r/pi`` too high (DESIGN.md); fitting ``d`` instead uses the known shape and is unbiased.
Hypotheses: three points define a circle (centre, normal, radius); a circle whose radius is
within ``r`` of ``R`` is a candidate ring, its centre moved by ``r/2`` against the normal
(towards the tube's mid-plane; visible points lie on the upper half). Hypotheses are scored
all at once as an (M, N) array with the MSAC cost ``sum(min(d^2, tau^2))`` (Torr and
Zisserman 2000), the best is refined by Levenberg-Marquardt on the inliers with the analytic
Jacobian of ``d`` (:func:`torus_jacobian`), re-selecting inliers between rounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_EPS = 1e-12


@dataclass(frozen=True)
class TorusFit:
    """A fitted torus.

    Attributes
    ----------
    centre : array, shape (3,), metres
    normal : array, shape (3,), unit axis (sign chosen by the caller's ``up`` direction)
    major_radius, tube_radius : float, metres (the known values unless refined)
    rms : float, metres, RMS torus distance over the inliers
    inliers : array, shape (N,), bool over the input points
    inlier_fraction : float
    coverage : float, fraction of 12 angular sectors around the axis holding inliers
    """

    centre: np.ndarray
    normal: np.ndarray
    major_radius: float
    tube_radius: float
    rms: float
    inliers: np.ndarray
    inlier_fraction: float
    coverage: float

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def torus_distance(
    points: np.ndarray, centre: np.ndarray, normal: np.ndarray, major_radius: float, tube_radius: float
) -> np.ndarray:
    """Signed distance of ``points`` (N, 3) to a torus; negative inside the tube. Shape (N,)."""
    q = points - centre
    h = q @ normal
    rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", q, q) - h * h, 0.0))
    return np.sqrt((rho - major_radius) ** 2 + h * h) - tube_radius


def torus_distance_many(
    points: np.ndarray, centres: np.ndarray, normals: np.ndarray, major_radius: float, tube_radius: float
) -> np.ndarray:
    """Distances of ``points`` (N, 3) to M tori (centres, normals (M, 3)); shape (M, N)."""
    q = points[None, :, :] - centres[:, None, :]
    h = np.einsum("mnk,mk->mn", q, normals)
    qq = np.einsum("mnk,mnk->mn", q, q)
    rho = np.sqrt(np.maximum(qq - h * h, 0.0))
    return np.sqrt((rho - major_radius) ** 2 + h * h) - tube_radius


def torus_jacobian(
    points: np.ndarray, centre: np.ndarray, normal: np.ndarray, t1: np.ndarray, t2: np.ndarray, major_radius: float
) -> np.ndarray:
    """Jacobian of :func:`torus_distance` w.r.t. (c_x, c_y, c_z, a, b, R, r), shape (N, 7).

    The axis is parametrised locally as ``n(a, b) = normalise(n + a t1 + b t2)`` with
    ``t1, t2`` (3,) orthonormal and orthogonal to ``n``; derivatives are at ``a = b = 0``.
    """
    q = points - centre
    h = q @ normal
    radial = q - h[:, None] * normal
    rho = np.maximum(np.linalg.norm(radial, axis=1), _EPS)
    e = np.maximum(np.sqrt((rho - major_radius) ** 2 + h * h), _EPS)
    u = radial / rho[:, None]
    J = np.empty((len(points), 7))
    # d rho / d c = -u, d h / d c = -n
    J[:, 0:3] = -(((rho - major_radius) / e)[:, None] * u + (h / e)[:, None] * normal)
    # d h / d a = q . t1, d rho / d a = -h (q . t1) / rho  =>  d e / d a = h (q . t1) R / (rho e)
    k = h * major_radius / (rho * e)
    J[:, 3] = k * (q @ t1)
    J[:, 4] = k * (q @ t2)
    J[:, 5] = -(rho - major_radius) / e
    J[:, 6] = -1.0
    return J


def circles_through(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circumscribed circles of M triangles (a, b, c each (M, 3)).

    Returns
    -------
    centres : (M, 3); normals : (M, 3) unit (NaN rows for degenerate triangles); radii : (M,)
    """
    u = b - a
    v = c - a
    w = np.cross(u, v)
    ww = np.einsum("ij,ij->i", w, w)
    uu = np.einsum("ij,ij->i", u, u)
    vv = np.einsum("ij,ij->i", v, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = (np.cross(w, u) * vv[:, None] + np.cross(v, w) * uu[:, None]) / (2.0 * ww[:, None])
        normals = w / np.sqrt(ww)[:, None]
    centres = a + offset
    radii = np.linalg.norm(offset, axis=1)
    return centres, normals, radii


def orthonormal_pair(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) orthogonal to the unit vector ``n`` and to each other."""
    x, y, z = float(n[0]), float(n[1]), float(n[2])
    # cross products written out: np.cross costs more than the arithmetic on 3-vectors
    # t1 = n x (1, 0, 0), or n x (0, 1, 0) when n is near the x axis
    t1 = np.array([0.0, z, -y]) if abs(x) < 0.9 else np.array([-z, 0.0, x])
    t1 /= np.sqrt(t1 @ t1)
    t2 = np.array([y * t1[2] - z * t1[1], z * t1[0] - x * t1[2], x * t1[1] - y * t1[0]])
    return t1, t2


def ransac_torus(
    points: np.ndarray,
    major_radius: float,
    tube_radius: float,
    *,
    rng: np.random.Generator,
    threshold: float = 0.0005,
    hypotheses: int = 160,
    up: np.ndarray | None = None,
    max_score_points: int = 250,
    refine_rounds: int = 2,
    refine_radii: bool = False,
) -> TorusFit | None:
    """Fit a torus of known radii to ``points`` (N, 3), robust to outliers.

    Parameters
    ----------
    threshold : inlier distance tau, metres (about three times the depth noise)
    hypotheses : number of 3-point samples, scored in one vectorised pass
    up : array, shape (3,), the side the camera looks from; the normal is returned in its
        hemisphere and the hypothesis centres are moved against it (visible points lie on
        the upper half of the tube). Default world ``+z``.
    max_score_points : score hypotheses on at most this many points (a random subset)
    refine_radii : also refine ``R`` and ``r`` (otherwise they stay at the known values)

    Returns
    -------
    TorusFit, or None when fewer than 3 points or no hypothesis is a plausible ring.
    """
    points = np.asarray(points, dtype=float)
    n_pts = len(points)
    if n_pts < 3:
        return None
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float) / np.linalg.norm(up)
    score_pts = points if n_pts <= max_score_points else points[rng.choice(n_pts, max_score_points, replace=False)]

    idx = rng.integers(0, n_pts, size=(hypotheses, 3))
    centres, normals, radii = circles_through(points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]])
    ok = np.isfinite(radii) & np.all(np.isfinite(normals), axis=1) & (np.abs(radii - major_radius) < tube_radius)
    if not ok.any():
        return None
    centres, normals = centres[ok], normals[ok]
    normals *= np.where(normals @ up < 0.0, -1.0, 1.0)[:, None]
    centres = centres - 0.5 * tube_radius * normals
    # two-stage scoring (preemptive RANSAC, Nister 2003): every hypothesis on a small subset,
    # the best eighth on the full scoring set
    pre = score_pts[rng.choice(len(score_pts), min(len(score_pts), max(40, len(score_pts) // 5)), replace=False)]
    d = torus_distance_many(pre, centres, normals, major_radius, tube_radius)
    keep = np.argsort(np.minimum(d * d, threshold * threshold).sum(axis=1))[: max(4, len(centres) // 8)]
    centres, normals = centres[keep], normals[keep]
    d = torus_distance_many(score_pts, centres, normals, major_radius, tube_radius)
    cost = np.minimum(d * d, threshold * threshold).sum(axis=1)
    best = int(np.argmin(cost))
    centre, normal = centres[best], normals[best]
    R, r = float(major_radius), float(tube_radius)

    for _ in range(max(1, refine_rounds)):
        inl = np.abs(torus_distance(points, centre, normal, R, r)) < threshold
        if inl.sum() < 6:
            return None
        centre, normal, R, r = refine_torus(points[inl], centre, normal, R, r, refine_radii=refine_radii, iterations=8)

    if normal @ up < 0.0:
        normal = -normal
    dist = torus_distance(points, centre, normal, R, r)
    inl = np.abs(dist) < threshold
    if inl.sum() < 3:
        return None
    rms = float(np.sqrt(np.mean(dist[inl] ** 2)))
    return TorusFit(centre, normal, R, r, rms, inl, float(inl.mean()), angular_coverage(points[inl], centre, normal))


def refine_torus(
    points: np.ndarray,
    centre: np.ndarray,
    normal: np.ndarray,
    major_radius: float,
    tube_radius: float,
    *,
    refine_radii: bool = False,
    iterations: int = 12,
    tol: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Levenberg-Marquardt least squares of :func:`torus_distance` over ``points`` (N, 3).

    Returns the refined (centre (3,), normal (3,), R, r). With ``refine_radii`` False the
    radii stay fixed. The step budget is ``iterations``.
    """
    c = np.array(centre, dtype=float)
    n = np.array(normal, dtype=float) / np.linalg.norm(normal)
    R, r = float(major_radius), float(tube_radius)
    cols = slice(0, 7) if refine_radii else slice(0, 5)
    lam = 1e-3
    res = torus_distance(points, c, n, R, r)
    cost = float(res @ res)
    for _ in range(iterations):
        t1, t2 = orthonormal_pair(n)
        J = torus_jacobian(points, c, n, t1, t2, R)[:, cols]
        JtJ = J.T @ J
        g = J.T @ res
        improved = False
        for _ in range(6):
            # Marquardt's scaling by diag(J^T J) makes the damping unit-free (metres vs radians).
            A = JtJ + lam * np.diag(np.diag(JtJ) + 1e-12)
            try:
                step = -np.linalg.solve(A, g)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            c_new = c + step[0:3]
            n_new = n + step[3] * t1 + step[4] * t2
            n_new /= np.linalg.norm(n_new)
            R_new, r_new = (R + step[5], r + step[6]) if refine_radii else (R, r)
            res_new = torus_distance(points, c_new, n_new, R_new, r_new)
            cost_new = float(res_new @ res_new)
            if cost_new < cost:
                converged = cost - cost_new < tol * max(cost, 1e-18) or np.linalg.norm(step[0:3]) < 1e-9
                c, n, R, r, res, cost = c_new, n_new, R_new, r_new, res_new, cost_new
                lam = max(lam / 10.0, 1e-9)
                improved = True
                break
            lam *= 10.0
        if not improved or converged:
            break
    return c, n, R, r


def angular_coverage(points: np.ndarray, centre: np.ndarray, normal: np.ndarray, sectors: int = 12) -> float:
    """Fraction of ``sectors`` equal angular sectors around the axis that hold a point."""
    if len(points) == 0:
        return 0.0
    t1, t2 = orthonormal_pair(normal)
    q = points - centre
    ang = np.arctan2(q @ t2, q @ t1)
    bins = np.floor((ang + np.pi) / (2 * np.pi) * sectors).astype(int) % sectors
    return float(len(np.unique(bins))) / sectors

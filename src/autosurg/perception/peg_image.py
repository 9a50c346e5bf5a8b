"""Pegs from the colour image where the depth has no return on them.

A stereo depth camera loses thin, tall objects: the band left of a near foreground edge
(an instrument shaft 8-12 cm from a D435) is not seen by the right imager, so a peg standing
in that band has no depth at all although the colour camera sees it (issue 12: the green
peg next to PSM2's shaft at its home pose). A real D435 does the same, so perception copes:
a peg is a vertical cylinder of known radius ``r`` and height ``h`` standing on the known base
plane, so its silhouette in a calibrated colour image fixes its foot.

Model: a colour pixel's ray crosses the slab between the plane (height 0) and height ``h``
along a segment whose foot-print on the plane is the 2-D segment from its height-``h``
point to its height-0 point; the ray hits the peg whose axis stands at ``a`` (plane
coordinates) exactly when that segment passes within ``r`` of ``a``. The foot ``a`` is fitted by
least squares on hinge residuals: the pixels of the peg's colour class must pass within
``r``, the board-like pixels around them (neither coloured nor grey) must not. Pixels of other
classes (a ring on the peg, an instrument in front) are occluders and say nothing.

Accepted only when the fitted silhouette explains the blob (see :class:`ImagePegConfig`)
and the blob's own depth returns, if any, do not lie behind the fitted peg: a ring arc, an
instrument's jaw or a shaft of the same colour class does not pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from autosurg.world import RING_COLOURS
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS

from .colour import ColourThresholds, classify_colours
from .observations import BasePlane
from .scene import PegCandidate, plane_basis

GREY_LABEL = len(RING_COLOURS)  # classify_colours' label of grey


@dataclass(frozen=True)
class CameraImage:
    """A colour image with its registered depth and the calibrated camera that took it.

    Attributes
    ----------
    rgb : (H, W, 3) uint8
    depth : (H, W) float32, metres along the optical axis, 0 where no return
    K : (3, 3) colour camera matrix, pixels
    T_world_camera : (4, 4) the camera's believed pose (OpenCV optical frame to world)
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray


@dataclass(frozen=True)
class ImagePegConfig:
    """Acceptance of a silhouette fit.

    Attributes
    ----------
    min_pixels : smallest blob worth a fit (a peg 0.3 m away is 8 px wide and >= 25 px long)
    min_recall : fraction of the blob's pixels the fitted silhouette must contain (its edge
        pixels are mixed, one pixel of a 8-14 px wide blob on each side)
    max_board_fraction : fraction of the fitted silhouette that may be board-like pixels
    min_class_fraction : fraction of the fitted silhouette that must be the blob's class (the
        rest may be occluded by other classes)
    depth_tolerance : a depth return of the blob farther along its ray than the peg's far side
        by more than this contradicts the peg: 3 sigma of the harshest profile's stereo noise
        at 0.25 m (3 x 0.7 mm, README: Measured figures) plus 1 mm, rounded to 3 mm
    min_depth_agreement : fraction of the blob's depth returns (of 3 or more) that must not
        contradict the peg
    max_pixels : largest blob worth a fit: a peg at the D435's nearest range with shift 60
        (0.115 m) is 21 x 155 px = 3300 px, a ring around it adds 3800 px; larger blobs (the
        board classed grey under dim light, a shaft) are not pegs
    margin_px : board-like pixels up to this far from the blob constrain the fit
    """

    min_pixels: int = 30
    max_pixels: int = 8000
    min_recall: float = 0.85
    max_board_fraction: float = 0.15
    min_class_fraction: float = 0.5
    depth_tolerance: float = 0.003
    min_depth_agreement: float = 0.5
    margin_px: int = 8


def image_peg_candidates(
    image: CameraImage,
    plane: BasePlane,
    thresholds: ColourThresholds,
    classes: list[str],
    known_feet: list[np.ndarray],
    *,
    peg_radius: float = PEG_RADIUS,
    peg_height: float = PEG_HEIGHT,
    config: ImagePegConfig | None = None,
) -> list[PegCandidate]:
    """Pegs of colour ``classes`` (ring colours and/or ``grey``) seen in ``image``.

    Parameters
    ----------
    known_feet : feet (3,) of pegs already found; blobs whose fit lands within 3 peg radii
        of one are that peg, not a new one

    Returns
    -------
    list of :class:`PegCandidate` with ``source="colour"``, ``height=peg_height``, ``support``
    the blob's pixel count and ``rms`` the RMS hinge residual (m).
    """
    cfg = config or ImagePegConfig()
    rgb = np.asarray(image.rgb)
    hgt, wid = rgb.shape[:2]
    labels = classify_colours(rgb.reshape(-1, 3).astype(np.float32) / 255.0, thresholds).reshape(hgt, wid)
    names = {c: i for i, c in enumerate(RING_COLOURS)} | {"grey": GREY_LABEL}
    board_like = labels < 0
    rays = _Rays(image, plane)
    out: list[PegCandidate] = []
    feet = [np.asarray(f, float) for f in known_feet]
    for cls in classes:
        same = labels == names[cls]
        n, comp, stats, _ = cv2.connectedComponentsWithStats(same.astype(np.uint8), connectivity=8)
        best: PegCandidate | None = None
        for k in range(1, n):
            if not cfg.min_pixels <= stats[k, cv2.CC_STAT_AREA] <= cfg.max_pixels:
                continue
            cand = _fit_blob(
                comp == k, stats[k], board_like, same, rays, image, plane, peg_radius, peg_height, cfg, cls
            )
            if cand is None or any(np.linalg.norm(cand.foot - f) < 3 * peg_radius for f in feet):
                continue
            if cls == "grey":
                out.append(cand)
                feet.append(cand.foot)
            elif best is None or cand.support > best.support:
                best = cand
        if best is not None:
            out.append(best)
            feet.append(best.foot)
    return out


class _Rays:
    """Colour-pixel rays as 2-D plane segments (height h point to height 0 point)."""

    def __init__(self, image: CameraImage, plane: BasePlane) -> None:
        T = np.asarray(image.T_world_camera, float)
        self.R, self.c = T[:3, :3], T[:3, 3]
        self.Kinv = np.linalg.inv(np.asarray(image.K, float))
        self.plane = plane
        self.origin, self.ex, self.ey = plane_basis(plane)

    def segments(self, u: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Plane coordinates (N, 2) of the rays of pixels (u, v) at height h and at height 0."""
        d = np.column_stack([u, v, np.ones_like(u)]).astype(float) @ self.Kinv.T @ self.R.T
        n = self.plane.normal
        h0 = float(self.c @ n + self.plane.offset)  # camera height above the plane
        dn = d @ n  # negative for rays going down
        with np.errstate(divide="ignore", invalid="ignore"):
            t_top, t_foot = (h - h0) / dn, -h0 / dn
        ok = dn < -1e-9
        t_top, t_foot = np.where(ok, t_top, np.nan), np.where(ok, t_foot, np.nan)

        def plane_xy(t: np.ndarray) -> np.ndarray:
            p = self.c + t[:, None] * d - self.origin
            return np.column_stack([p @ self.ex, p @ self.ey])

        return plane_xy(t_top), plane_xy(t_foot)

    def to_world(self, a: np.ndarray) -> np.ndarray:
        return self.origin + a[0] * self.ex + a[1] * self.ey


def _segment_distance(a: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance (N,) from the 2-D point a to segments p (N, 2) -> q (N, 2).

    Written per coordinate (the same sums of two products as the row-wise dot products and
    norm, half the time: a peg fit evaluates it thousands of times on a few thousand rays)."""
    px, py = p[:, 0], p[:, 1]
    dx, dy = q[:, 0] - px, q[:, 1] - py
    ax, ay = float(a[0]), float(a[1])
    t = ((ax - px) * dx + (ay - py) * dy) / np.maximum(dx * dx + dy * dy, 1e-18)
    np.clip(t, 0.0, 1.0, out=t)
    ex, ey = px + t * dx - ax, py + t * dy - ay
    return np.sqrt(ex * ex + ey * ey)


def _score(a: np.ndarray, p: np.ndarray, q: np.ndarray, r: float, cls_px: np.ndarray, board_px: np.ndarray) -> float:
    """Class pixels the silhouette of axis ``a`` covers, less three per board pixel it covers."""
    hit = _segment_distance(a, p, q) <= r
    return float((hit & cls_px).sum() - 3 * (hit & board_px).sum())


def _fit_blob(
    blob: np.ndarray,
    stat: np.ndarray,
    board_like: np.ndarray,
    same_class: np.ndarray,
    rays: _Rays,
    image: CameraImage,
    plane: BasePlane,
    r: float,
    h: float,
    cfg: ImagePegConfig,
    cls: str,
) -> PegCandidate | None:
    x0, y0, w, hh = (int(s) for s in stat[:4])
    m = cfg.margin_px
    ys = slice(max(y0 - m, 0), min(y0 + hh + m, blob.shape[0]))
    xs = slice(max(x0 - m, 0), min(x0 + w + m, blob.shape[1]))
    win_blob, win_board, win_class = blob[ys, xs], board_like[ys, xs], same_class[ys, xs]
    vv, uu = np.mgrid[ys, xs]
    inside = win_blob.ravel()
    outside = win_board.ravel()
    u, v = uu.ravel().astype(float), vv.ravel().astype(float)
    p, q = rays.segments(u, v, h)
    if not np.all(np.isfinite(p[inside])):
        return None

    finite = np.all(np.isfinite(p), axis=1)
    p, q = (
        np.where(finite[:, None], p, 1e3),
        np.where(finite[:, None], q, 1e3),
    )  # rays not reaching the plane hit nothing

    # A ring of the peg's colour around it merges with it into one blob: choose the axis
    # among the blob's rays (mid-height points) that best explains the class pixels and not
    # the board, then fit on the blob pixels near that silhouette only.
    mids = 0.5 * (p[inside] + q[inside])
    starts = np.vstack([mids.mean(axis=0), mids[:: max(len(mids) // 64, 1)]])
    cls_px, board_px = win_class.ravel(), outside
    scores = [_score(a0, p, q, r, cls_px, board_px) for a0 in starts]
    a0 = starts[int(np.argmax(scores))]
    near = inside & (_segment_distance(a0, p, q) <= r + 0.001)
    pin, qin, pout, qout = p[near], q[near], p[outside], q[outside]

    def residual(a: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [np.maximum(_segment_distance(a, pin, qin) - r, 0.0), np.maximum(r - _segment_distance(a, pout, qout), 0.0)]
        )

    sol = least_squares(residual, a0, method="trf", x_scale=r, max_nfev=200)
    a = sol.x
    hit = _segment_distance(a, p, q) <= r
    # grey: the whole blob must be the peg (a grey instrument shaft is a grey blob much larger
    # than a peg); a colour: only the blob near the silhouette (the rest may be its ring)
    base = inside if cls == "grey" else near
    recall = (hit & base).sum() / max(base.sum(), 1)
    n_hit = max(hit.sum(), 1)
    if recall < cfg.min_recall or (hit & outside).sum() / n_hit > cfg.max_board_fraction:
        return None
    if (hit & cls_px).sum() / n_hit < cfg.min_class_fraction:
        return None
    foot = rays.to_world(a)
    if not _depth_agrees(image, uu.ravel()[near], vv.ravel()[near], foot, plane, r, h, cfg):
        return None
    return PegCandidate(cls, foot, float(h), int(near.sum()), float(np.sqrt(np.mean(sol.fun**2))), "colour")


def _depth_agrees(
    image: CameraImage,
    u: np.ndarray,
    v: np.ndarray,
    foot: np.ndarray,
    plane: BasePlane,
    r: float,
    h: float,
    cfg: ImagePegConfig,
) -> bool:
    """Whether the blob's own depth returns leave room for the fitted peg: a return farther
    along its ray than the peg's far side contradicts it (the ray would have stopped at the
    peg); nearer returns are occluders or flying pixels and say nothing."""
    z = np.asarray(image.depth)[v, u].astype(float)
    ok = z > 0
    if not ok.any():
        return True
    d = np.column_stack([u[ok], v[ok], np.ones(ok.sum())]) @ np.linalg.inv(np.asarray(image.K, float)).T
    T = np.asarray(image.T_world_camera, float)
    c, dw = T[:3, 3], d @ T[:3, :3].T  # ray origin and directions (unnormalised: depth z at t = z)
    n = plane.normal
    # ray parameter of the closest approach to the vertical axis through foot (horizontal components)
    rel, dh = c - foot, dw - np.outer(dw @ n, n)
    relh = rel - (rel @ n) * n
    t_axis = -(dh @ relh) / np.maximum(np.einsum("ij,ij->i", dh, dh), 1e-18)
    far_side = t_axis * np.linalg.norm(dw, axis=1) + r + cfg.depth_tolerance  # metres along the ray
    behind = z[ok] * np.linalg.norm(dw, axis=1) > far_side
    return not (behind.sum() >= 3 and behind.mean() > 1.0 - cfg.min_depth_agreement)

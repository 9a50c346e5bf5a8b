"""The paper's Vision Algorithm (Ginesi et al. 2020, Alg. 1) on world-frame RGB point clouds.

First usable frame: subsample, estimate the base plane (RANSAC) and the static pegs
(position, colour, grey ones included). Every frame: check the cloud, check the board is
still in view, then per ring colour: colour segmentation (HSV, :mod:`.colour`), Euclidean
clustering, a known-radii RANSAC torus fit per cluster with least-squares refinement
(:mod:`.torus`); the best-fitting cluster is the ring. Points of known pegs are removed
before clustering, so a ring touching the peg of its colour is not merged with it and the
peg is never taken for the ring.

Order of operations, chosen for speed (30 Hz on two cores): the cheap saturation mask runs
on the full cloud first and the voxel grid subsamples only the candidate points; for those
points this is the same as subsampling first, since the voxel grid acts per point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from autosurg.world import GREY_PEGS as GREY_DEFAULT
from autosurg.world import RING_COLOURS
from autosurg.world.scene import PEG_HEIGHT, PEG_RADIUS, RING_MAJOR_RADIUS, RING_TUBE_RADIUS

from .cloud import check_cloud, euclidean_clusters, voxel_subsample
from .colour import ColourThresholds, classify_colours, saturated_mask
from .observations import STATUS_NO_BOARD, STATUS_OK, BasePlane, PegObservation, RingObservation, VisionResult
from .peg_image import CameraImage, image_peg_candidates
from .scene import board_visible, fit_base_plane, name_pegs, peg_candidates
from .torus import TorusFit, angular_coverage, ransac_torus, refine_torus, torus_distance

#: A peg found on a later frame is new only this far (m) from every known peg: the layout's
#: pegs stand 35 mm or more apart, a peg found twice within millimetres.
NEW_PEG_SEPARATION = 0.015


@dataclass(frozen=True)
class VisionConfig:
    """Tunable parameters of the pipeline (metres unless stated).

    Attributes
    ----------
    scene_voxel : voxel size for the first-frame plane and peg estimation
    ring_voxel : voxel size for the per-frame ring candidates
    plane_threshold : RANSAC inlier distance of the base plane
    max_board_offset : a plane farther than this from the world origin (the board's top
        centre) is not the board: the camera pose is known to a few centimetres at worst
    min_ring_height : candidate points closer than this to the base plane are board, not ring
    peg_margin : points within peg radius + this of a known peg axis belong to the peg
    cluster_tolerance : Euclidean clustering distance
    min_ring_points : smallest cluster (and inlier set) worth a torus fit
    torus_threshold : torus-distance inlier threshold tau (about 3x the depth noise)
    hypotheses : RANSAC 3-point samples per cluster
    max_rms : a torus fit with a larger inlier RMS is not a ring
    min_inlier_fraction : a cluster with fewer torus inliers than this fraction is not a ring
    min_coverage : fraction of angular sectors the inliers must cover
    """

    scene_voxel: float = 0.001
    ring_voxel: float = 0.001
    plane_threshold: float = 0.001
    max_board_offset: float = 0.1
    min_ring_height: float = 0.0004
    peg_margin: float = 0.0006
    cluster_tolerance: float = 0.0016
    min_ring_points: int = 25
    torus_threshold: float = 0.0005
    hypotheses: int = 128
    max_rms: float = 0.0004
    min_inlier_fraction: float = 0.5
    min_coverage: float = 0.4
    major_radius: float = RING_MAJOR_RADIUS
    tube_radius: float = RING_TUBE_RADIUS
    peg_radius: float = PEG_RADIUS
    peg_height: float = PEG_HEIGHT
    colours: ColourThresholds = field(default_factory=ColourThresholds)


class Vision:
    """Stateful pipeline: holds the static scene (plane, pegs) found on the first usable frame.

    Parameters
    ----------
    config : VisionConfig
    seed : seeds every random choice (RANSAC samples, subsets); recorded in ``self.seed``
    viewpoint : array, shape (3,), camera position in the world frame (optional). Ring
        normals are returned on the base plane's upper side; the viewpoint only orients
        the hypotheses towards the visible half of the tube (default: along the plane normal).
    expected_pegs : peg name -> (x, y), used only to name the grey pegs
    """

    def __init__(
        self,
        config: VisionConfig | None = None,
        *,
        seed: int = 0,
        viewpoint: np.ndarray | None = None,
        expected_pegs: dict[str, tuple[float, float]] | None = None,
    ) -> None:
        self.config = config or VisionConfig()
        self.seed = int(seed)
        self.viewpoint = None if viewpoint is None else np.asarray(viewpoint, dtype=float).reshape(3)
        self.expected_pegs = expected_pegs
        self.reset()

    def reset(self) -> None:
        """Forget the static scene (the next usable frame estimates it again)."""
        self.rng = np.random.default_rng(self.seed)
        self.plane: BasePlane | None = None
        self.pegs: dict[str, PegObservation] = {}
        self._seek_pegs = False

    # ------------------------------------------------------------------ per frame
    def process(
        self, points: np.ndarray, colours: np.ndarray, timestamp: float = float("nan"), image: CameraImage | None = None
    ) -> VisionResult:
        """Run the pipeline on one cloud.

        Parameters
        ----------
        points : (N, 3) world frame, metres; colours : (N, 3) RGB in [0, 1]
        timestamp : time of the frame, copied into every observation
        image : the frame's colour image, registered depth and camera (optional); on the frame
            that estimates the static scene it finds the pegs the depth missed (a stereo
            camera's occlusion band next to an instrument, :mod:`.peg_image`)

        Returns
        -------
        VisionResult; its status says why a frame was refused (then no ring is retrieved).
        """
        cfg = self.config
        check = check_cloud(points, colours)
        n_in = _length(points)
        # an ``ok`` check always carries the cleaned arrays
        if check.status != STATUS_OK or check.points is None or check.colours is None:
            return self._refused(check.status, check.message, timestamp, n_in, check.dropped_non_finite)
        pts, cols = check.points, check.colours
        plane = self.plane
        if plane is None:
            sub_p, sub_c = voxel_subsample(pts, cols, cfg.scene_voxel)
            plane = fit_base_plane(
                sub_p, seed=self.seed, threshold=cfg.plane_threshold, max_offset=cfg.max_board_offset
            )
            if plane is None:
                return self._refused(
                    STATUS_NO_BOARD, "No board plane was found in the frame.", timestamp, n_in, check.dropped_non_finite
                )
            self.plane = plane
            self.pegs = self._find_pegs(sub_p, sub_c, plane, image)
        elif not board_visible(pts, plane, self.rng):
            return self._refused(
                STATUS_NO_BOARD,
                "The board is no longer in view (too few points on the base plane).",
                timestamp,
                n_in,
                check.dropped_non_finite,
            )
        elif self._seek_pegs:
            self._seek_pegs = False
            self._add_missing_pegs(*voxel_subsample(pts, cols, cfg.scene_voxel), plane, image)

        mask = saturated_mask(cols, cfg.colours)
        cand_p, cand_c = pts[mask], cols[mask]
        cand_p, cand_c = voxel_subsample(cand_p, cand_c, cfg.ring_voxel)
        keep = plane.height(cand_p) > cfg.min_ring_height
        keep &= ~self._in_pegs(cand_p, plane)
        cand_p, cand_c = cand_p[keep], cand_c[keep]
        labels = classify_colours(cand_c, cfg.colours)
        rings = {c: self._ring(c, cand_p[labels == i], timestamp) for i, c in enumerate(RING_COLOURS)}
        return VisionResult(
            STATUS_OK, "", rings, dict(self.pegs), plane, timestamp, n_in, len(cand_p), check.dropped_non_finite
        )

    def seek_missing_pegs(self) -> None:
        """Look again, on the next frame processed, for the expected pegs the first frame did
        not show (an instrument in front of one at its start pose); the ones found are added
        to :attr:`pegs`, the others stay missing."""
        self._seek_pegs = True

    # ------------------------------------------------------------------ helpers
    def _add_missing_pegs(
        self, points: np.ndarray, colours: np.ndarray, plane: BasePlane, image: CameraImage | None
    ) -> None:
        """Add the pegs found in this frame under names not known yet, each farther than
        :data:`NEW_PEG_SEPARATION` from every known peg (a peg seen twice keeps its first pose)."""
        for name, peg in self._find_pegs(points, colours, plane, image).items():
            if name in self.pegs:
                continue
            if all(np.linalg.norm(peg.position - p.position) > NEW_PEG_SEPARATION for p in self.pegs.values()):
                self.pegs[name] = peg

    def _find_pegs(
        self, points: np.ndarray, colours: np.ndarray, plane: BasePlane, image: CameraImage | None
    ) -> dict[str, PegObservation]:
        """Pegs from the cloud; with ``image``, the colours (and, up to the expected count, the
        grey pegs) the cloud lacks are looked for in the colour image."""
        cfg = self.config
        found = peg_candidates(
            points, colours, plane, cfg.colours, peg_radius=cfg.peg_radius, peg_height=cfg.peg_height
        )
        if image is not None:
            have = {f.colour for f in found}
            missing = [c for c in RING_COLOURS if c not in have]
            n_grey = sum(1 for name in (self.expected_pegs or GREY_DEFAULT) if name.startswith("grey"))
            if sum(f.colour == "grey" for f in found) < n_grey:
                missing.append("grey")
            if missing:
                found += image_peg_candidates(
                    image,
                    plane,
                    cfg.colours,
                    missing,
                    [f.foot for f in found],
                    peg_radius=cfg.peg_radius,
                    peg_height=cfg.peg_height,
                )
        return name_pegs(found, plane, self.expected_pegs)

    def _refused(self, status: str, message: str, timestamp: float, n_in: int, dropped: int) -> VisionResult:
        rings = {
            c: RingObservation(c, False, reason=f"frame refused ({status})", timestamp=timestamp) for c in RING_COLOURS
        }
        return VisionResult(status, message, rings, dict(self.pegs), self.plane, timestamp, n_in, 0, dropped)

    def _in_pegs(self, points: np.ndarray, plane: BasePlane) -> np.ndarray:
        inside = np.zeros(len(points), dtype=bool)
        if not self.pegs or len(points) == 0:
            return inside
        cfg = self.config
        h = plane.height(points)
        for peg in self.pegs.values():
            q = points - peg.position
            radial = q - np.outer(q @ peg.axis, peg.axis)
            inside |= (np.einsum("ij,ij->i", radial, radial) < (cfg.peg_radius + cfg.peg_margin) ** 2) & (
                h < peg.height + cfg.peg_margin
            )
        return inside

    def _ring(self, colour: str, points: np.ndarray, timestamp: float) -> RingObservation:
        cfg = self.config
        if len(points) < cfg.min_ring_points:
            return RingObservation(
                colour, False, reason=f"only {len(points)} {colour} points in view", timestamp=timestamp
            )
        clusters = euclidean_clusters(points, cfg.cluster_tolerance, cfg.min_ring_points)
        if not clusters:
            return RingObservation(
                colour,
                False,
                reason=f"no {colour} cluster of {cfg.min_ring_points} points or more",
                timestamp=timestamp,
            )
        best: tuple[TorusFit, np.ndarray] | None = None
        reasons = []
        for idx in clusters:
            cp = points[idx]
            up = self._up(cp)
            fit = ransac_torus(
                cp,
                cfg.major_radius,
                cfg.tube_radius,
                rng=self.rng,
                threshold=cfg.torus_threshold,
                hypotheses=cfg.hypotheses,
                up=up,
            )
            why = self._reject(fit)
            if fit is None or why:
                reasons.append(why)
                continue
            if (
                best is None
                or fit.n_inliers > best[0].n_inliers
                or (fit.n_inliers == best[0].n_inliers and fit.rms < best[0].rms)
            ):
                best = (fit, cp)
        if best is None:
            return RingObservation(
                colour, False, reason=f"no {colour} cluster fits a ring ({'; '.join(reasons[:3])})", timestamp=timestamp
            )
        fit, _ = best
        # A ring split into arcs (occluded by a jaw or a peg) gives several clusters: gather the
        # inliers of the best torus among all points of the colour and refine once more.
        dist = torus_distance(points, fit.centre, fit.normal, cfg.major_radius, cfg.tube_radius)
        inl = np.abs(dist) < cfg.torus_threshold
        if inl.sum() > fit.n_inliers:
            c, n, _, _ = refine_torus(points[inl], fit.centre, fit.normal, cfg.major_radius, cfg.tube_radius)
            dist = torus_distance(points, c, n, cfg.major_radius, cfg.tube_radius)
            inl = np.abs(dist) < cfg.torus_threshold
        else:
            c, n = fit.centre, fit.normal
        up = self.plane.normal if self.plane is not None else np.array([0.0, 0.0, 1.0])
        if n @ up < 0:
            n = -n
        return RingObservation(
            colour,
            True,
            centre=c,
            normal=n,
            rms=float(np.sqrt(np.mean(dist[inl] ** 2))),
            inlier_fraction=fit.inlier_fraction,
            coverage=angular_coverage(points[inl], c, n),
            n_points=int(inl.sum()),
            points=points[inl],
            timestamp=timestamp,
        )

    def _up(self, cluster: np.ndarray) -> np.ndarray:
        if self.viewpoint is not None:
            v = self.viewpoint - cluster.mean(axis=0)
            return v / np.linalg.norm(v)
        return self.plane.normal if self.plane is not None else np.array([0.0, 0.0, 1.0])

    def _reject(self, fit: TorusFit | None) -> str:
        cfg = self.config
        if fit is None:
            return "no ring-sized circle among the samples"
        if fit.n_inliers < cfg.min_ring_points:
            return f"{fit.n_inliers} torus inliers"
        if fit.rms > cfg.max_rms:
            return f"torus RMS {fit.rms * 1e3:.2f} mm"
        if fit.inlier_fraction < cfg.min_inlier_fraction:
            return f"inlier fraction {fit.inlier_fraction:.2f}"
        if fit.coverage < cfg.min_coverage:
            return f"arc coverage {fit.coverage:.2f}"
        return ""


def _length(points: object) -> int:
    """Points handed in (0 for anything without a length: a ragged list, None, a scalar)."""
    try:
        return int(len(points))  # type: ignore[arg-type]
    except TypeError:
        return 0

"""Perception: ring and peg poses from RGB-D point clouds (the paper's Vision Algorithm).

Notation, once for the package: clouds are ``points`` (N, 3) in the ``world`` frame (board
centre, z up), metres, with ``colours`` (N, 3) RGB in [0, 1], as
:meth:`autosurg.interfaces.DepthCamera.point_cloud` returns them. A torus has centre ``c``
(3,), unit axis ``n`` (3,), major radius ``R`` and tube radius ``r``; its distance function
is ``sqrt((rho - R)^2 + h^2) - r`` (:mod:`.torus`). ``T_a_b`` maps frame-b coordinates to
frame a. Every random choice is drawn from a seeded ``numpy.random.Generator``.

Modules: :mod:`.cloud` (checks, voxel grid, Euclidean clustering), :mod:`.colour` (HSV
segmentation and its thresholds), :mod:`.scene` (base plane, pegs), :mod:`.torus`
(RANSAC + least squares), :mod:`.vision` (the pipeline), :mod:`.handeye` (camera
calibration), :mod:`.synthetic` (an analytic ray-cast camera for tests and benchmarks).
"""

from .cloud import CloudCheck, check_cloud, euclidean_clusters, voxel_subsample
from .colour import ColourThresholds, classify_colours, rgb_to_hsv
from .observations import (
    STATUS_BAD_SHAPE,
    STATUS_EMPTY,
    STATUS_NO_BOARD,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_OUT_OF_RANGE,
    STATUS_TOO_LARGE,
    STATUSES,
    BasePlane,
    PegObservation,
    RingObservation,
    VisionResult,
)
from .peg_image import CameraImage, ImagePegConfig, image_peg_candidates
from .scene import PegCandidate, detect_pegs, fit_base_plane, name_pegs, peg_candidates
from .torus import TorusFit, ransac_torus, refine_torus, torus_distance
from .vision import Vision, VisionConfig

__all__ = [
    "BasePlane",
    "CameraImage",
    "CloudCheck",
    "ImagePegConfig",
    "PegCandidate",
    "image_peg_candidates",
    "name_pegs",
    "peg_candidates",
    "ColourThresholds",
    "PegObservation",
    "RingObservation",
    "STATUSES",
    "STATUS_BAD_SHAPE",
    "STATUS_EMPTY",
    "STATUS_NON_FINITE",
    "STATUS_NO_BOARD",
    "STATUS_OK",
    "STATUS_OUT_OF_RANGE",
    "STATUS_TOO_LARGE",
    "TorusFit",
    "Vision",
    "VisionConfig",
    "VisionResult",
    "check_cloud",
    "classify_colours",
    "detect_pegs",
    "euclidean_clusters",
    "fit_base_plane",
    "ransac_torus",
    "refine_torus",
    "rgb_to_hsv",
    "torus_distance",
    "voxel_subsample",
]

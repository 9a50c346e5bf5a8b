"""Ground truth of what a camera can see of a ring: for measuring perception, never for the
supervisor.

A ring counts as *visible* to a camera in proportion to the points of its camera-facing
surface that lie inside the image and are the first thing the camera's ray meets: a ring
partly outside the field of view, or under an instrument's shaft or jaws, is partly visible.
Perception cannot be asked to find what no pixel shows; the detection figures of the
benchmarks (:mod:`autosurg.campaign.metrics`) count a ring only when enough of it is visible.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from autosurg.interfaces import CameraIntrinsics
from autosurg.world.scene import RING_MAJOR_RADIUS, RING_TUBE_RADIUS

#: Points sampled on the ring's core circle.
VISIBILITY_SAMPLES = 48
#: The sampled points sit this fraction of the tube radius in front of the core circle, towards
#: the camera, so that a ray aimed at one meets the ring's own near surface first.
_SURFACE_DEPTH = 0.8


def ring_visible_fraction(
    model: Any,
    data: Any,
    T_world_ring: np.ndarray,
    ring_geoms: set[int],
    T_world_view: np.ndarray,
    K: CameraIntrinsics,
    geomgroup: np.ndarray,
    samples: int = VISIBILITY_SAMPLES,
) -> float:
    """Fraction in [0, 1] of a ring's camera-facing surface points that the camera sees.

    Parameters
    ----------
    model, data : the MuJoCo model and data of the scene (the current physics state)
    T_world_ring : (4, 4) the ring's true pose, its plane the frame's xy plane
    ring_geoms : MuJoCo geom ids of the ring
    T_world_view : (4, 4) the camera's true pose (OpenCV optical frame to world)
    K : the camera's intrinsics (image size for the field of view)
    geomgroup : (6,) uint8, the geom groups the camera renders (hidden geoms are not seen and
        hide nothing)
    samples : points on the core circle

    A point counts when it projects inside the image and the camera's ray towards it first
    meets one of ``ring_geoms``.
    """
    c, R = T_world_ring[:3, 3], T_world_ring[:3, :3]
    origin = np.ascontiguousarray(T_world_view[:3, 3], dtype=np.float64)
    a = 2.0 * np.pi * np.arange(samples) / samples
    core = c + (RING_MAJOR_RADIUS * np.column_stack([np.cos(a), np.sin(a), np.zeros(samples)])) @ R.T
    rays = core - origin
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    p = core - rays * (_SURFACE_DEPTH * RING_TUBE_RADIUS)
    T_view_world = np.linalg.inv(T_world_view)
    pc = p @ T_view_world[:3, :3].T + T_view_world[:3, 3]
    z = np.where(pc[:, 2] > 0.0, pc[:, 2], np.nan)
    u, v = K.fx * pc[:, 0] / z + K.cx, K.fy * pc[:, 1] / z + K.cy
    in_image = (u >= 0.0) & (u < K.width) & (v >= 0.0) & (v < K.height)  # NaN compares False
    # one batched MuJoCo ray cast for every sample (the camera's renderer does the same)
    hit = np.empty(samples, dtype=np.int32)
    dist = np.empty(samples, dtype=np.float64)
    mujoco.mj_multiRay(
        model, data, origin, np.ascontiguousarray(rays).ravel(), geomgroup, 1, -1, hit, dist, None, samples, 5.0
    )
    on_ring = np.isin(hit, np.fromiter(ring_geoms, dtype=np.int32, count=len(ring_geoms)))
    return float(np.count_nonzero(in_image & on_ring)) / samples


__all__ = ["VISIBILITY_SAMPLES", "ring_visible_fraction"]

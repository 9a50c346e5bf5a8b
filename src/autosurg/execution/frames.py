"""Camera frames for the report, annotated with what the supervisor believed at that moment.

Each perceived ring is drawn where perception put it: its rim (the circle of major radius
about the sighted centre, in the sighted plane) projected through the camera's pinhole model,
and its colour name beside it. The banner says when the frame was taken and why.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from autosurg.world.scene import RING_MAJOR_RADIUS

#: BGR-free drawing colours (RGB, 0-255) of the ring colours' outlines.
_OUTLINE = {"red": (255, 40, 40), "green": (30, 200, 30), "blue": (40, 90, 255), "yellow": (255, 210, 0)}


def project(points_world: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of world points (N, 3) in an OpenCV optical frame (z forward); NaN behind."""
    T = np.linalg.inv(T_world_camera)
    pc = points_world @ T[:3, :3].T + T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (pc @ K.T)[:, :2] / pc[:, 2:3]
    uv[pc[:, 2] <= 1e-6] = np.nan
    return uv


def _rim(centre: np.ndarray, normal: np.ndarray, n: int = 48) -> np.ndarray:
    """(n, 3) points of the ring's centre-line circle in its plane (world frame)."""
    normal = normal / max(np.linalg.norm(normal), 1e-12)
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return centre + RING_MAJOR_RADIUS * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)


def annotate_frame(
    rgb: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray, rings: Mapping[str, Any], t: float, label: str
) -> np.ndarray:
    """A copy of ``rgb`` (H, W, 3) uint8 with the perceived rings drawn and a caption banner.

    Parameters
    ----------
    K : (3, 3) camera matrix; T_world_camera : (4, 4) the camera pose the supervisor uses
    rings : colour -> sighting with ``centre`` (3,) and ``normal`` (3,) in the world frame
    t, label : simulated time (s) and the moment's name, written on the banner
    """
    import cv2

    img = np.ascontiguousarray(rgb.copy())
    h, w = img.shape[:2]
    for colour, s in rings.items():
        uv = project(_rim(np.asarray(s.centre, float), np.asarray(s.normal, float)), K, T_world_camera)
        if not np.isfinite(uv).all():
            continue
        outline = _OUTLINE.get(colour, (255, 255, 255))
        pts = np.round(uv).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], True, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.polylines(img, [pts], True, outline, 1, cv2.LINE_AA)
        x, y = int(uv[:, 0].max()) + 4, int(uv[:, 1].min())
        # a black halo under the colour, as the outline above, readable on any background
        for text_rgb, thickness in (((0, 0, 0), 3), (outline, 1)):
            cv2.putText(
                img,
                f"{colour} (seen)",
                (min(x, w - 90), max(y, 28)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                text_rgb,
                thickness,
                cv2.LINE_AA,
            )
    cv2.rectangle(img, (0, 0), (w, 18), (20, 20, 20), -1)
    caption = f"t = {t:.2f} s: {label}"
    cv2.putText(
        img, caption[: max(10, w // 7)], (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA
    )
    return img


__all__ = ["annotate_frame", "project"]

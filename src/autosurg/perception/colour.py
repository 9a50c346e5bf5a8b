"""Colour segmentation in HSV, robust to shading.

Shading (diffuse light falling off with the angle to the surface, shadows) scales R, G and B
together: it lowers the value V but leaves hue H and saturation S unchanged, so the classes
are defined on H and S and V only has to clear a darkness floor. Specular highlights add
white and lower S, hence a moderate saturation floor.

Thresholds (documented here once; :class:`ColourThresholds` holds them):

=========  =====================================================================
class      rule (H in degrees, S and V in [0, 1])
=========  =====================================================================
coloured   S >= 0.40 and V >= 0.12
red        coloured and hue within 22 deg of 0 deg  (nominal 0.85, 0.10, 0.10)
yellow     coloured and hue within 22 deg of 53 deg (nominal 0.90, 0.80, 0.10)
green      coloured and hue within 30 deg of 130 deg (nominal 0.10, 0.70, 0.20)
blue       coloured and hue within 30 deg of 228 deg (nominal 0.10, 0.25, 0.85)
grey       S <= 0.15 and 0.12 <= V <= 0.85 (pegs only; the board is told apart by
           the base plane, not by colour)
=========  =====================================================================

Nominal hues are those of :data:`autosurg.world.COLOUR_RGB`. The red/yellow windows are
narrower because those hues are only 53 deg apart; a point takes the nearest nominal hue
and is unclassified when outside that colour's window.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from autosurg.world import COLOUR_RGB, RING_COLOURS


def rgb_to_hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees in [0, 360)), saturation and value in [0, 1] of colours ``rgb`` (N, 3) in [0, 1]."""
    rgb = np.asarray(rgb, dtype=np.float32)
    mx = rgb.max(axis=1)
    mn = rgb.min(axis=1)
    delta = mx - mn
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(mx > 0, delta / mx, 0.0)
        rc = (mx - rgb[:, 0]) / delta
        gc = (mx - rgb[:, 1]) / delta
        bc = (mx - rgb[:, 2]) / delta
    h = np.where(rgb[:, 0] == mx, bc - gc, np.where(rgb[:, 1] == mx, 2.0 + rc - bc, 4.0 + gc - rc))
    h = np.where(delta > 0, (h * 60.0) % 360.0, 0.0)
    return h.astype(np.float32), s.astype(np.float32), mx


def _nominal_hue(colour: str) -> float:
    h, _, _ = rgb_to_hsv(np.array([COLOUR_RGB[colour]]))
    return float(h[0])


@dataclass(frozen=True)
class ColourThresholds:
    """HSV thresholds of the colour classes (see the module docstring for the table)."""

    min_saturation: float = 0.40
    min_value: float = 0.12
    hue_window_deg: dict[str, float] = field(
        default_factory=lambda: {"red": 22.0, "yellow": 22.0, "green": 30.0, "blue": 30.0}
    )
    grey_max_saturation: float = 0.15
    grey_value_range: tuple[float, float] = (0.12, 0.85)

    def nominal_hues(self) -> dict[str, float]:
        return {c: _nominal_hue(c) for c in RING_COLOURS}


def saturated_mask(colours: np.ndarray, th: ColourThresholds) -> np.ndarray:
    """Cheap first pass over the whole cloud: True where a point can belong to a colour class.

    Only max/min per point (no hue), so it runs on every pixel of a frame in a few ms.
    """
    r, g, b = colours[:, 0], colours[:, 1], colours[:, 2]
    # column-wise maximum/minimum: much faster than reducing along a length-3 axis
    mx = np.maximum(np.maximum(r, g), b)
    mn = np.minimum(np.minimum(r, g), b)
    return (mx >= th.min_value) & (mx - mn >= th.min_saturation * mx)


def classify_colours(colours: np.ndarray, th: ColourThresholds) -> np.ndarray:
    """Colour class of each point, ``colours`` (N, 3) in [0, 1].

    Returns
    -------
    labels : array, shape (N,), int: index into :data:`RING_COLOURS`, ``len(RING_COLOURS)``
        for grey, -1 for unclassified.
    """
    h, s, v = rgb_to_hsv(colours)
    labels = np.full(len(colours), -1, dtype=np.int16)
    coloured = (s >= th.min_saturation) & (v >= th.min_value)
    hues = th.nominal_hues()
    best_dist = np.full(len(colours), np.inf, dtype=np.float32)
    for i, c in enumerate(RING_COLOURS):
        dist = np.abs((h - hues[c] + 180.0) % 360.0 - 180.0)
        take = coloured & (dist < best_dist)
        best_dist = np.where(take, dist, best_dist)
        labels = np.where(take, i, labels)
    for i, c in enumerate(RING_COLOURS):
        labels[(labels == i) & (best_dist > th.hue_window_deg[c])] = -1
    grey = (s <= th.grey_max_saturation) & (v >= th.grey_value_range[0]) & (v <= th.grey_value_range[1])
    labels[grey] = len(RING_COLOURS)
    return labels


def class_name(label: int) -> str | None:
    """Name of a label from :func:`classify_colours` (None for unclassified)."""
    if label < 0:
        return None
    return RING_COLOURS[label] if label < len(RING_COLOURS) else "grey"

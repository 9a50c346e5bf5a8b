"""The D435's stereo depth and colour errors, as pure functions on images (no MuJoCo).

Depth (:func:`stereo_depth`), on the ideal depth image ``z`` (H, W) of the depth sensor
(left imager, :data:`autosurg.interfaces.D435`), in this order:

1. disparity ``d = f B / z``; a pixel the right imager (``B`` along +x) cannot see — a
   nearer surface to its right maps onto the same right-image column — has no return (the
   occlusion band left of every foreground edge);
2. edges: pixels within one pixel of a depth jump larger than ``edge_jump_mm`` have no return
   with probability ``edge_hole_prob``, else with ``flying_pixel_prob`` a depth drawn
   uniformly between the nearest and farthest depth of their 3x3 neighbourhood (a pixel
   that mixes both sides);
3. thin structures: a pixel with a depth jump within half the matching window both to its
   left and to its right (along the baseline: the window sees both sides) has no return with
   probability ``thin_hole_prob`` (a 4 mm peg is 8-9 pixels wide at 0.2 m);
4. noise in disparity, ``d + s n`` with ``s = subpixel * rms_factor`` pixels and ``n`` a
   unit-variance field correlated over the ``correlation_px`` window (white noise box-filtered
   over the window and rescaled), so that the depth RMS is Intel's ``z^2 s / (f B)``;
5. random dropout, and no return outside the depth range (``MinZ = f B / (shift + 126)``
   and ``MaxZ = f B / shift`` with the profile's disparity shift, or ``min_depth_m``).

Registration (:func:`register_depth`): every depth pixel is back-projected at its depth,
moved into the colour camera's frame (``T_colour_depth``) and splatted over the colour
pixels its footprint covers, nearest depth winning (a z-buffer), as the SDK's
align-to-colour does; colour pixels that no depth pixel reaches have no return (what the
colour camera sees behind a foreground edge and the depth sensor does not).

Colour (:func:`colour_errors`): per-channel gain (white balance x brightness x slow drift,
:meth:`autosurg.sim.errors.EpisodeErrors.lighting`) and additive Gaussian noise.

Noise fields are cut at a random offset out of a bank twice the image size in each direction,
drawn once per camera (:class:`NoiseBank`): frames see different, independent-looking noise
at a fraction of the cost of drawing it anew.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import DTypeLike

from autosurg.interfaces import CameraIntrinsics, D435Spec

from ._stereo_kernels import COLOUR_FUNCTIONS, EDGE, FLAG_FUNCTIONS, NO_RETURN, NOISE_FUNCTIONS, SPLAT_FUNCTIONS, THIN
from ._stereo_kernels import DEFAULT as DEFAULT_KERNEL
from .realism import CameraErrors


class NoiseBank:
    """Pre-drawn unit-variance noise of ``shape`` (H, W[, C]), correlated over a ``window``
    (odd box, 1: white), cut per frame at a random offset of a field twice as large."""

    def __init__(
        self, shape: tuple[int, ...], rng: np.random.Generator, window: int = 1, dtype: DTypeLike = np.float32
    ) -> None:
        big = (2 * shape[0], 2 * shape[1], *shape[2:])
        field = rng.standard_normal(big, dtype=np.float32)
        if window > 1:
            field = cv2.blur(field, (window, window), borderType=cv2.BORDER_REFLECT) * np.float32(window)
        self.field = field.astype(dtype)
        self.shape = shape

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """A noise image of the bank's shape (a view; do not modify it)."""
        h, w = self.shape[:2]
        y, x = int(rng.integers(0, h + 1)), int(rng.integers(0, w + 1))
        return self.field[y : y + h, x : x + w]


def occluded_in_right(disparity: np.ndarray, valid: np.ndarray, tol: float = 0.5) -> np.ndarray:
    """Pixels (H, W) of the left image that the right imager (at +B) does not see: a pixel
    ``u`` maps to right-image column ``u - d(u)``; it is hidden when a nearer pixel to its
    right maps at least ``tol`` pixels further left (the numpy reference of the flags kernel)."""
    h, w = disparity.shape
    xr = np.where(valid, np.arange(w, dtype=np.float32)[None, :] - disparity, np.float32(np.inf))
    suffix = np.minimum.accumulate(xr[:, ::-1], axis=1)[:, ::-1]  # min over columns >= u
    right_min = np.full_like(xr, np.inf)
    right_min[:, :-1] = suffix[:, 1:]
    return valid & (right_min < xr - tol)


def stereo_depth(
    z: np.ndarray,
    spec: D435Spec,
    cam: CameraErrors,
    rng: np.random.Generator,
    bank: NoiseBank,
    min_depth: float | None = None,
    kernel: str | None = None,
) -> np.ndarray:
    """Depth image (H, W) float32 m (0: no return) that the D435 reports for the ideal depth
    ``z`` (H, W) of its depth sensor (0: nothing); ``cam`` holds the error sizes
    (:class:`autosurg.sim.realism.CameraErrors`), ``bank`` the correlated noise, ``kernel``
    picks the implementation (:mod:`autosurg.sim._stereo_kernels`, default numba)."""
    k = kernel or DEFAULT_KERNEL
    z = np.ascontiguousarray(z, dtype=np.float32)
    fb = np.float32(spec.depth.fx * spec.baseline)
    flags = np.empty(z.shape, dtype=np.uint8)
    half = max(cam.correlation_px // 2, 1)
    FLAG_FUNCTIONS[k](z, fb, np.float32(cam.edge_jump_mm * 1e-3), half, np.float32(0.5), flags)
    keep = (flags & NO_RETURN) == 0
    out_z = z.copy()
    if cam.thin_hole_prob > 0 and cam.correlation_px > 1:
        thin = np.flatnonzero(keep & ((flags & THIN) != 0))
        keep.flat[thin[rng.random(thin.size) < cam.thin_hole_prob]] = False
    idx = np.flatnonzero(keep & ((flags & EDGE) != 0))
    if idx.size and (cam.edge_hole_prob > 0 or cam.flying_pixel_prob > 0):
        r = rng.random(idx.size)
        keep.flat[idx[r < cam.edge_hole_prob]] = False
        fly = idx[(r >= cam.edge_hole_prob) & (r < cam.edge_hole_prob + cam.flying_pixel_prob)]
        if fly.size:
            # a depth between the nearest and the farthest of the 3x3 neighbourhood's returns
            h, w = z.shape
            vv, uu = np.divmod(fly, w)
            nb = z[np.clip(vv[:, None] + _DV[None, :], 0, h - 1), np.clip(uu[:, None] + _DU[None, :], 0, w - 1)]
            lo = np.where(nb > 0, nb, np.float32(np.inf)).min(axis=1)
            hi = nb.max(axis=1)
            t = rng.random(fly.size).astype(np.float32)
            out_z.flat[fly] = lo + t * (hi - lo)
    if cam.dropout > 0:
        n_drop = int(rng.binomial(z.size, cam.dropout))
        keep.flat[rng.integers(0, z.size, n_drop)] = False
    s = np.float32(cam.subpixel * cam.rms_factor)
    noise = bank.draw(rng) if s > 0 else np.zeros(z.shape, np.float32)
    near, far = spec.depth_range(getattr(cam, "disparity_shift_px", 0.0))
    lo_z = np.float32(near if min_depth is None else min_depth)
    out = np.empty(z.shape, dtype=np.float32)
    NOISE_FUNCTIONS[k](out_z, keep, np.ascontiguousarray(noise), fb, s, lo_z, np.float32(far), out)
    return out


_DV = np.array([-1, -1, -1, 0, 0, 0, 1, 1, 1])
_DU = np.array([-1, 0, 1, -1, 0, 1, -1, 0, 1])
_DV.flags.writeable = False
_DU.flags.writeable = False


class Registration:
    """Depth (``K_depth``) to colour (``K_colour``) registration of a D435 whose
    ``T_colour_depth`` is a translation (the rotation is neglected, see the spec)."""

    def __init__(self, K_depth: CameraIntrinsics, K_colour: CameraIntrinsics, T_colour_depth: np.ndarray) -> None:
        if not np.allclose(T_colour_depth[:3, :3], np.eye(3)):
            raise ValueError("Expected a depth-to-colour extrinsic without rotation.")
        t = T_colour_depth[:3, 3]
        if abs(t[1]) > 1e-12 or abs(t[2]) > 1e-12:
            raise ValueError("Expected a depth-to-colour offset along x only.")
        self.Kd, self.Kc = K_depth, K_colour
        self.shift = np.float32(K_colour.fx * t[0])  # colour pixels at 1 m of depth
        s = K_colour.fx / K_depth.fx
        u = np.arange(K_depth.width, dtype=np.float32)
        v = np.arange(K_depth.height, dtype=np.float32)
        # footprint of a depth pixel [u - 0.5, u + 0.5] in colour columns, before the parallax
        self.u0 = (s * (u - 0.5 - K_depth.cx) + K_colour.cx).astype(np.float32)
        self.u1 = (s * (u + 0.5 - K_depth.cx) + K_colour.cx).astype(np.float32)
        # rows do not depend on depth (no y offset): the colour rows each depth row covers
        sy = K_colour.fy / K_depth.fy
        self.r0 = np.ceil(sy * (v - 0.5 - K_depth.cy) + K_colour.cy).astype(np.int64)
        self.r1 = np.floor(sy * (v + 0.5 - K_depth.cy) + K_colour.cy - 1e-6).astype(np.int64)

    def __call__(self, depth: np.ndarray, kernel: str | None = None) -> np.ndarray:
        """Registered depth (colour H, W) float32 m (0: no return) of ``depth`` (depth H, W);
        ``kernel``: a key of :data:`autosurg.sim._stereo_kernels.SPLAT_FUNCTIONS` (default
        numba when available)."""
        Kc = self.Kc
        out = np.full(Kc.height * Kc.width, np.inf, dtype=np.float32)
        splat = SPLAT_FUNCTIONS[kernel or DEFAULT_KERNEL]
        splat(
            np.ascontiguousarray(depth, dtype=np.float32), self.u0, self.u1, self.r0, self.r1, self.shift, out, Kc.width
        )
        out[~np.isfinite(out)] = 0.0
        return out.reshape(Kc.height, Kc.width)


def colour_errors(
    rgb: np.ndarray, gain: np.ndarray, noise: np.ndarray | None, sigma: float, kernel: str | None = None
) -> np.ndarray:
    """Colour image (H, W, 3) uint8 seen with per-channel ``gain`` (3,) and unit noise
    ``noise`` (H, W, 3) scaled by ``sigma`` levels."""
    n = np.zeros(rgb.shape, np.float32) if noise is None or sigma <= 0 else np.ascontiguousarray(noise, np.float32)
    out = np.empty(rgb.shape, dtype=np.uint8)
    COLOUR_FUNCTIONS[kernel or DEFAULT_KERNEL](
        np.ascontiguousarray(rgb), np.asarray(gain, np.float32), n, np.float32(sigma if noise is not None else 0.0), out
    )
    return out


__all__ = ["NoiseBank", "Registration", "colour_errors", "occluded_in_right", "stereo_depth"]

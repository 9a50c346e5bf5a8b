"""Per-pixel kernels of the D435 model (:mod:`autosurg.sim.stereo`).

Each kernel has two interchangeable implementations with the same signature, registered in
:data:`SPLAT_FUNCTIONS`, :data:`FLAG_FUNCTIONS` and :data:`NOISE_FUNCTIONS`: ``"numpy"`` (the
reference, always available) and ``"numba"`` (explicit loops, used by default when numba
imports; the tests check that both give the same images).

``flags(z, fb, jump, half, tol, out)``: for the ideal depth ``z`` (H, W) float32 (0: nothing)
writes into ``out`` (H, W) uint8 the bits :data:`NO_RETURN` (nothing there, or hidden from
the right imager at ``+B``: a pixel ``u`` maps to right-image column ``u - fb / z``, hidden
when a pixel to its right maps more than ``tol`` further left), :data:`EDGE` (a 4-neighbour
differs by more than ``jump`` m, nothing counting as 10 m) and :data:`THIN` (a horizontal
jump within ``half`` pixels on both sides).

``noise(z, keep, n, fb, s, lo, hi, out)``: ``out = fb / (fb / z + s n)`` where ``keep`` and
the result lies in ``[lo, hi]``, else 0 (float32 images).

``colour(rgb, gain, n, sigma, out)``: ``out = clip(rgb * gain + sigma n + 0.5)`` as uint8
(``rgb``, ``out`` (H, W, 3) uint8, ``gain`` (3,) float32, ``n`` (H, W, 3) float32).

``splat(depth, u0, u1, r0, r1, shift, out, width)``: every depth pixel ``(v, u)`` with
``z = depth[v, u] > 0`` covers the colour columns ``ceil(u0[u] + shift / z)`` ..
``floor(u1[u] + shift / z - 1e-6)`` and rows ``r0[v]`` .. ``r1[v]`` (clipped to the image);
``out`` (colour H * W, float32, initialised to +inf) keeps the nearest depth per colour pixel.
"""

from __future__ import annotations

import numpy as np

#: A scalar argument of the kernels: they compute in float32 (the numba kernels are compiled
#: for np.float32 scalars, which is what :mod:`autosurg.sim.stereo` passes).
Scalar32 = float | np.float32


def splat_numpy(
    depth: np.ndarray,
    u0: np.ndarray,
    u1: np.ndarray,
    r0: np.ndarray,
    r1: np.ndarray,
    shift: Scalar32,
    out: np.ndarray,
    width: int,
) -> None:
    height = out.size // width
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    par = np.float32(shift) / z
    c0 = np.ceil(u0[u] + par).astype(np.int64)
    c1 = np.floor(u1[u] + par - np.float32(1e-6)).astype(np.int64)
    ra, rb = r0[v], r1[v]
    for dc in range(3):  # a footprint is 1.44 colour pixels wide: at most 2 columns and rows
        cc = c0 + dc
        okc = (cc <= c1) & (cc >= 0) & (cc < width)
        for dr in range(3):
            rr = ra + dr
            ok = okc & (rr <= rb) & (rr >= 0) & (rr < height)
            if ok.any():
                np.minimum.at(out, rr[ok] * width + cc[ok], z[ok])


NO_RETURN, EDGE, THIN = 1, 2, 4
FAR = 10.0  # depth (m) that "nothing" counts as for the edge test


def flags_numpy(z: np.ndarray, fb: Scalar32, jump: Scalar32, half: int, tol: Scalar32, out: np.ndarray) -> None:
    h, w = z.shape
    valid = z > 0
    d = np.where(valid, np.float32(fb) / np.where(valid, z, np.float32(1.0)), np.float32(0.0))
    xr = np.where(valid, np.arange(w, dtype=np.float32)[None, :] - d, np.float32(np.inf))
    suffix = np.minimum.accumulate(xr[:, ::-1], axis=1)[:, ::-1]  # min over columns >= u
    right_min = np.full_like(xr, np.inf)
    right_min[:, :-1] = suffix[:, 1:]
    hidden = ~valid | (right_min < xr - np.float32(tol))
    zz = np.where(valid, z, np.float32(FAR))
    dx = np.abs(np.diff(zz, axis=1)) > jump
    dy = np.abs(np.diff(zz, axis=0)) > jump
    edge = np.zeros(z.shape, dtype=bool)
    edge[:, 1:] |= dx
    edge[:, :-1] |= dx
    edge[1:, :] |= dy
    edge[:-1, :] |= dy
    c = np.zeros(z.shape, dtype=np.int32)  # c[:, j]: jumps between columns k, k+1 with k < j
    np.cumsum(dx, axis=1, out=c[:, 1:])
    u = np.arange(w)
    left = c[:, u] - c[:, np.clip(u - half, 0, w - 1)]  # jumps k in [u - half, u - 1]
    right = c[:, np.clip(u + half, 0, w - 1)] - c[:, u]  # jumps k in [u, u + half - 1]
    thin = (left > 0) & (right > 0)
    out[...] = hidden * NO_RETURN + edge * EDGE + thin * THIN


def noise_numpy(
    z: np.ndarray,
    keep: np.ndarray,
    n: np.ndarray,
    fb: Scalar32,
    s: Scalar32,
    lo: Scalar32,
    hi: Scalar32,
    out: np.ndarray,
) -> None:
    fb, s = np.float32(fb), np.float32(s)
    d = fb / np.where(keep, z, np.float32(1.0)) + s * n
    r = np.where(d > 0, fb / np.maximum(d, np.float32(1e-6)), np.float32(0.0))
    out[...] = np.where(keep & (r >= lo) & (r <= hi), r, np.float32(0.0))


def colour_numpy(rgb: np.ndarray, gain: np.ndarray, n: np.ndarray, sigma: Scalar32, out: np.ndarray) -> None:
    v = rgb.astype(np.float32) * gain + np.float32(sigma) * n + np.float32(0.5)
    out[...] = np.clip(v, 0, 255).astype(np.uint8)


SPLAT_FUNCTIONS = {"numpy": splat_numpy}
FLAG_FUNCTIONS = {"numpy": flags_numpy}
NOISE_FUNCTIONS = {"numpy": noise_numpy}
COLOUR_FUNCTIONS = {"numpy": colour_numpy}
DEFAULT = "numpy"

try:  # numba is a dependency, but the NumPy path must keep working without it
    import numba as _nb

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only on installs without numba
    HAVE_NUMBA = False

if HAVE_NUMBA:

    @_nb.njit(cache=True, nogil=True)
    def splat_numba(
        depth: np.ndarray,
        u0: np.ndarray,
        u1: np.ndarray,
        r0: np.ndarray,
        r1: np.ndarray,
        shift: Scalar32,
        out: np.ndarray,
        width: int,
    ) -> None:  # pragma: no cover - compiled
        height = out.size // width
        hd, wd = depth.shape
        for v in range(hd):
            ra = max(r0[v], 0)
            rb = min(r1[v], height - 1)
            if ra > rb:
                continue
            for u in range(wd):
                z = depth[v, u]
                if z <= 0.0:
                    continue
                par = np.float32(shift) / z
                ca = int(np.ceil(u0[u] + par))
                cb = int(np.floor(u1[u] + par - np.float32(1e-6)))
                ca = max(ca, 0)
                cb = min(cb, width - 1)
                for r in range(ra, rb + 1):
                    base = r * width
                    for c in range(ca, cb + 1):
                        if z < out[base + c]:
                            out[base + c] = z

    @_nb.njit(cache=True, nogil=True)
    def flags_numba(
        z: np.ndarray, fb: Scalar32, jump: Scalar32, half: int, tol: Scalar32, out: np.ndarray
    ) -> None:  # pragma: no cover - compiled
        h, w = z.shape
        jumps = np.zeros(w + 1, dtype=np.int32)  # prefix counts of horizontal jumps in a row
        for v in range(h):
            right_min = np.inf
            for u in range(w - 1, -1, -1):
                zu = z[v, u]
                flag = 0
                if zu > 0.0:
                    xr = np.float32(u) - fb / zu
                    if right_min < xr - tol:
                        flag = NO_RETURN
                    if xr < right_min:
                        right_min = xr
                else:
                    flag = NO_RETURN
                out[v, u] = flag
            jumps[0] = 0
            for u in range(w):
                zu = z[v, u] if z[v, u] > 0.0 else FAR
                e = False
                if u + 1 < w:
                    zn = z[v, u + 1] if z[v, u + 1] > 0.0 else FAR
                    jx = abs(zn - zu) > jump
                    e = e or jx
                    jumps[u + 1] = jumps[u] + (1 if jx else 0)
                if u > 0:
                    zn = z[v, u - 1] if z[v, u - 1] > 0.0 else FAR
                    e = e or abs(zn - zu) > jump
                if v > 0:
                    zn = z[v - 1, u] if z[v - 1, u] > 0.0 else FAR
                    e = e or abs(zn - zu) > jump
                if v + 1 < h:
                    zn = z[v + 1, u] if z[v + 1, u] > 0.0 else FAR
                    e = e or abs(zn - zu) > jump
                if e:
                    out[v, u] |= EDGE
            for u in range(w):
                a = u - half if u - half > 0 else 0
                b = u + half if u + half < w - 1 else w - 1
                if jumps[u] - jumps[a] > 0 and jumps[b] - jumps[u] > 0:
                    out[v, u] |= THIN

    @_nb.njit(cache=True, nogil=True)
    def noise_numba(
        z: np.ndarray,
        keep: np.ndarray,
        n: np.ndarray,
        fb: Scalar32,
        s: Scalar32,
        lo: Scalar32,
        hi: Scalar32,
        out: np.ndarray,
    ) -> None:  # pragma: no cover - compiled
        h, w = z.shape
        for v in range(h):
            for u in range(w):
                r = np.float32(0.0)
                if keep[v, u]:
                    d = fb / z[v, u] + s * n[v, u]
                    if d > 0.0:
                        r = fb / max(d, np.float32(1e-6))
                    if r < lo or r > hi:
                        r = np.float32(0.0)
                out[v, u] = r

    @_nb.njit(cache=True, nogil=True)
    def colour_numba(
        rgb: np.ndarray, gain: np.ndarray, n: np.ndarray, sigma: Scalar32, out: np.ndarray
    ) -> None:  # pragma: no cover - compiled
        h, w, c = rgb.shape
        for v in range(h):
            for u in range(w):
                for k in range(c):
                    x = np.float32(rgb[v, u, k]) * gain[k] + sigma * n[v, u, k] + np.float32(0.5)
                    if x < 0.0:
                        x = np.float32(0.0)
                    elif x > 255.0:
                        x = np.float32(255.0)
                    out[v, u, k] = np.uint8(x)

    SPLAT_FUNCTIONS["numba"] = splat_numba
    COLOUR_FUNCTIONS["numba"] = colour_numba
    FLAG_FUNCTIONS["numba"] = flags_numba
    NOISE_FUNCTIONS["numba"] = noise_numba
    DEFAULT = "numba"

__all__ = [
    "COLOUR_FUNCTIONS",
    "DEFAULT",
    "EDGE",
    "FLAG_FUNCTIONS",
    "NOISE_FUNCTIONS",
    "NO_RETURN",
    "SPLAT_FUNCTIONS",
    "THIN",
    "colour_numpy",
    "flags_numpy",
    "noise_numpy",
    "splat_numpy",
]

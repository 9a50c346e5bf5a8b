"""A simulated Intel RealSense D435 on the endoscope arm (implements ``DepthCamera``).

Rendering: MuJoCo's OpenGL renderer offscreen through EGL (``MUJOCO_GL=egl``), one pass
reading colour and depth together; where no GL context can be made (no EGL), a ray-cast
fallback (``mujoco.mj_multiRay`` through every pixel, Lambert shading of the geom colour
under a head light) gives the same geometry. Depth is along the optical axis (z of the
OpenCV optical frame), in metres, aligned with the colour image.

Noise model (:class:`DepthNoise`; D435-like, parameters from the sensor's published
characteristics, values ours):

* axial noise, Gaussian, sigma(z) = subpixel * z^2 / (focal_px * baseline) — the stereo
  depth-RMS formula with subpixel 0.08, baseline 50 mm, depth focal length 385 px:
  0.17 mm at 0.2 m, 0.66 mm at 0.4 m;
* no return (depth 0) nearer than ``min_depth`` = 0.105 m or beyond ``max_depth``;
* pixel dropout: each pixel independently with probability ``dropout`` (0.5 %);
* edge dropout: a pixel whose depth differs from a 4-neighbour's by more than
  ``edge_jump`` (4 mm) is dropped with probability ``edge_dropout`` (0.5), as stereo
  matching fails at occlusion boundaries;
* colour noise: Gaussian, ``rgb_sigma`` (2) intensity levels.

Frames are dropped and rings hidden when a fault of :mod:`autosurg.sim.faults` says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from autosurg.interfaces import CameraIntrinsics, RGBDFrame

from .model import HIDDEN_GROUP

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

BACKENDS: tuple[str, ...] = ("auto", "egl", "raycast")


@dataclass(frozen=True)
class DepthNoise:
    """D435-like depth and colour noise (see the module docstring)."""

    subpixel: float = 0.08
    baseline: float = 0.050
    focal_px: float = 385.0
    min_depth: float = 0.105
    max_depth: float = 3.0
    dropout: float = 0.005
    edge_jump: float = 0.004
    edge_dropout: float = 0.5
    rgb_sigma: float = 2.0

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Axial standard deviation (m) at depth ``z`` (m)."""
        return self.subpixel * np.asarray(z) ** 2 / (self.focal_px * self.baseline)


#: No noise, no dropout (still the 0.105 m minimum depth): for ground-truth comparisons.
NO_NOISE = DepthNoise(subpixel=0.0, dropout=0.0, edge_dropout=0.0, rgb_sigma=0.0)


def apply_noise(rgb: np.ndarray, depth: np.ndarray, noise: DepthNoise, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Noisy copies of an ideal frame: rgb (H, W, 3) uint8, depth (H, W) float32 metres.

    float32 draws and random numbers only where needed keep this at a few ms per frame.
    """
    z = depth.astype(np.float32)
    valid = (z >= noise.min_depth) & (z <= noise.max_depth)
    if noise.edge_dropout > 0:
        jump = np.zeros(z.shape, dtype=bool)
        dz_x = np.abs(np.diff(z, axis=1)) > noise.edge_jump
        dz_y = np.abs(np.diff(z, axis=0)) > noise.edge_jump
        jump[:, 1:] |= dz_x
        jump[:, :-1] |= dz_x
        jump[1:, :] |= dz_y
        jump[:-1, :] |= dz_y
        idx = np.flatnonzero(jump)
        valid.flat[idx[rng.random(idx.size) < noise.edge_dropout]] = False
    if noise.dropout > 0:
        # a binomial count of pixels, drawn uniformly (with replacement: negligible at 0.5 %)
        k = int(rng.binomial(z.size, noise.dropout))
        valid.flat[rng.integers(0, z.size, k)] = False
    if noise.subpixel > 0:
        z = z + rng.standard_normal(z.shape, dtype=np.float32) * noise.sigma(z).astype(np.float32)
    out_depth = np.where(valid, z, np.float32(0.0))
    if noise.rgb_sigma > 0:
        jitter = rng.standard_normal(rgb.shape, dtype=np.float32) * np.float32(noise.rgb_sigma)
        rgb = np.clip(rgb + jitter, 0, 255).astype(np.uint8)
    return rgb, out_depth


def pixel_rays(K: CameraIntrinsics) -> np.ndarray:
    """Unit ray of every pixel in the optical frame, shape (H, W, 3) (pixel centres at
    integer coordinates)."""
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    d = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(u.shape)], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def backproject(depth: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points of the pixels with depth > 0.

    Returns
    -------
    points : array, shape (N, 3), world frame
    index : array, shape (N,), flat pixel indices (row-major) of the points
    """
    v, u = np.nonzero(depth > 0)
    z = depth[v, u].astype(np.float64)
    pc = np.column_stack([(u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z])
    pw = pc @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    return pw, v * depth.shape[1] + u


class SimCamera:
    """The endoscope's RGB-D camera on a :class:`autosurg.sim.world.SimWorld`.

    Parameters
    ----------
    world : SimWorld
    noise : DepthNoise, default D435-like; :data:`NO_NOISE` for ideal frames
    seed : int, seeds the noise (recorded in :attr:`seed`)
    backend : "auto" (EGL, else ray cast), "egl" or "raycast"

    Attributes
    ----------
    intrinsics : CameraIntrinsics (640 x 480)
    T_world_camera : array, shape (4, 4), OpenCV optical frame to world
    backend : the backend in use
    """

    def __init__(self, world, noise: DepthNoise | None = None, seed: int = 0, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            raise ValueError(f"Expected a camera backend in {BACKENDS}, got {backend!r}.")
        self.world = world
        self.noise = DepthNoise() if noise is None else noise
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.intrinsics: CameraIntrinsics = world.layout.intrinsics
        self.T_world_camera: np.ndarray = world.layout.T_world_camera.copy()
        self.frames_captured = 0
        self.frames_dropped = 0
        self._gl = None
        self._rays_cam = pixel_rays(self.intrinsics)
        if backend in ("auto", "egl"):
            try:
                self._init_gl()
                self.backend = "egl"
            except Exception as exc:  # no EGL/GL on this machine
                if backend == "egl":
                    raise RuntimeError(f"EGL rendering is not available ({exc}).") from None
                self.backend = "raycast"
        else:
            self.backend = "raycast"

    # ------------------------------------------------------------------ GL
    def _init_gl(self) -> None:
        m = self.world.model
        K = self.intrinsics
        ctx = mujoco.GLContext(K.width, K.height)
        ctx.make_current()
        con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        scn = mujoco.MjvScene(m, maxgeom=4000)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = m.camera("endoscope").id
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]
        opt.sitegroup[:] = 0
        self._gl = (ctx, con, scn, cam, opt, mujoco.MjrRect(0, 0, K.width, K.height))
        self._rgb = np.empty((K.height, K.width, 3), dtype=np.uint8)
        self._depth = np.empty((K.height, K.width), dtype=np.float32)

    def _render_gl(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.world.model, self.world.data
        ctx, con, scn, cam, opt, rect = self._gl
        ctx.make_current()
        mujoco.mjv_updateScene(m, d, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
        mujoco.mjr_render(rect, scn, con)
        mujoco.mjr_readPixels(self._rgb, self._depth, rect, con)
        near = m.vis.map.znear * m.stat.extent
        far = m.vis.map.zfar * m.stat.extent
        zbuf = np.flipud(self._depth).astype(np.float64)
        depth = near / (1.0 - zbuf * (1.0 - near / far))
        depth[zbuf >= 1.0] = 0.0  # background: no return
        return np.flipud(self._rgb).copy(), depth.astype(np.float32)

    def close(self) -> None:
        """Free the GL resources (in this camera's own context: freeing them while another
        camera's context is current would delete that camera's buffers)."""
        if self._gl is not None:
            ctx, con = self._gl[0], self._gl[1]
            self._gl = None
            ctx.make_current()
            con.free()
            ctx.free()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ ray cast
    def _render_raycast(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.world.model, self.world.data
        K = self.intrinsics
        R, p = self.T_world_camera[:3, :3], self.T_world_camera[:3, 3]
        rays = (self._rays_cam.reshape(-1, 3) @ R.T).copy()
        n = rays.shape[0]
        geomid = np.empty(n, dtype=np.int32)
        dist = np.empty(n, dtype=np.float64)
        normal = np.empty(3 * n, dtype=np.float64)
        group = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
        mujoco.mj_multiRay(m, d, p.astype(np.float64), rays.ravel(), group, 1, -1, geomid, dist, normal, n, 5.0)
        hit = (geomid >= 0) & (dist > 0)
        depth = np.where(hit, dist * self._rays_cam.reshape(-1, 3)[:, 2], 0.0)
        nrm = normal.reshape(-1, 3)
        lambert = np.clip(-np.sum(nrm * rays, axis=1), 0.0, 1.0)  # head light along the ray
        base = m.geom_rgba[np.where(hit, geomid, 0), :3]
        rgb = np.where(hit[:, None], base * (0.45 + 0.5 * lambert[:, None]), 0.0)
        rgb = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return rgb.reshape(K.height, K.width, 3), depth.reshape(K.height, K.width).astype(np.float32)

    # ------------------------------------------------------------------ protocol
    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Ideal (noise-free) RGB (H, W, 3) uint8 and depth (H, W) float32 metres, with the
        rings occluded by faults hidden; ignores frame drops."""
        w = self.world
        hidden = [g for c in w.occluded_rings() for g in w._ring_geoms[c]]
        saved = w.model.geom_group[hidden].copy()
        w.model.geom_group[hidden] = HIDDEN_GROUP
        try:
            return self._render_gl() if self.backend == "egl" else self._render_raycast()
        finally:
            w.model.geom_group[hidden] = saved

    def capture(self) -> RGBDFrame | None:
        """The current view with the noise model applied, or None when a fault drops it."""
        self.frames_captured += 1
        t = self.world.time
        if self.world.frame_dropped(t):
            self.frames_dropped += 1
            return None
        rgb, depth = self.render()
        rgb, depth = apply_noise(rgb, depth, self.noise, self.rng)
        return RGBDFrame(rgb=rgb, depth=depth, timestamp=t)

    def point_cloud(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """World-frame points (N, 3) and their RGB colours (N, 3) in [0, 1] for the pixels of
        ``frame`` with depth (pixels without a return are left out)."""
        pts, idx = backproject(frame.depth, self.intrinsics, self.T_world_camera)
        colours = frame.rgb.reshape(-1, 3)[idx].astype(np.float64) / 255.0
        return pts, colours

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) (u, v) of world points (N, 3)."""
        T = np.linalg.inv(self.T_world_camera)
        pc = np.asarray(points_world, float) @ T[:3, :3].T + T[:3, 3]
        K = self.intrinsics
        return np.column_stack([K.fx * pc[:, 0] / pc[:, 2] + K.cx, K.fy * pc[:, 1] / pc[:, 2] + K.cy])


__all__ = ["BACKENDS", "DepthNoise", "NO_NOISE", "SimCamera", "apply_noise", "backproject", "pixel_rays"]

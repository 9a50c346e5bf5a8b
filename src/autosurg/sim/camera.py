"""The simulated Intel RealSense D435 on the endoscope arm (implements ``DepthCamera``).

The camera is :data:`autosurg.interfaces.D435` (the code base's one camera specification);
frames are 640x480 colour images with depth registered to them, in the colour camera's
OpenCV optical frame (depth along z, metres, 0 where there is no return).

Rendering: MuJoCo's OpenGL renderer offscreen through EGL (``MUJOCO_GL=egl``); where no GL
context can be made, a ray-cast fallback (``mujoco.mj_multiRay`` through every pixel, Lambert
shading of the geom colour under a head light) gives the same geometry.

Two pipelines, chosen by the world's error model (``world.realism.camera.model``):

* ``direct`` (profile ``ideal``, the camera as it was before the error model): one pass
  renders colour and depth at the colour camera; :class:`DepthNoise` adds independent
  axial Gaussian noise sigma(z) = rms_factor * subpixel * z^2 / (f * baseline) (Intel's
  formula at the depth stream's f = 427 px: 0.15 mm at 0.2 m), no return nearer than
  ``min_depth`` (0.105 m, the paper's D435 minimum) or beyond ``max_depth``, 0.5 % random
  dropout, 50 % dropout at depth jumps over 4 mm, colour noise of 2 levels;
* ``stereo`` (profiles ``dvrk``, ``harsh``): colour is rendered at the colour camera and
  depth at the depth sensor (848x480, f = 427 px, 14.6 mm along the colour camera's +x), the
  stereo model of :mod:`autosurg.sim.stereo` is applied to the depth image (correlated
  disparity noise, occlusion band, edge holes and flying pixels, thin structures, MinZ),
  the depth is registered to the colour image, and the colour gets the episode's lighting
  (white balance, brightness and its slow drift) and noise.

``T_world_camera`` is what the system believes about the camera's pose: the layout's nominal
pose until a calibration assigns its estimate (with profile ``ideal`` the nominal pose is
the true one); the true pose is :meth:`autosurg.sim.world.SimWorld.camera_transform`.
Frames are dropped and rings hidden when a fault of :mod:`autosurg.sim.faults` says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from autosurg.interfaces import D435, CameraIntrinsics, RGBDFrame

from .model import HIDDEN_GROUP
from .realism import CameraErrors
from .stereo import NoiseBank, Registration, colour_errors, stereo_depth

if TYPE_CHECKING:
    from .errors import EpisodeErrors
    from .layout import SceneLayout
    from .realism import RealismProfile

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

BACKENDS: tuple[str, ...] = ("auto", "egl", "raycast")


class CameraWorld(Protocol):
    """What the camera reads of a world: a :class:`autosurg.sim.world.SimWorld`, or a view of
    one at another instant (the ROS camera process's)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    layout: SceneLayout
    realism: RealismProfile
    errors: EpisodeErrors

    @property
    def time(self) -> float: ...

    def frame_dropped(self, t: float | None = None) -> bool: ...

    def occluded_rings(self, t: float | None = None) -> set[str]: ...

    def ring_geom_ids(self, ring: str) -> list[int]: ...

    def ring_transform(self, ring: str) -> np.ndarray: ...


_GEOM_GROUPS = [1, 1, 1, 0, 0, 0]


@dataclass(frozen=True)
class DepthNoise:
    """Noise of the ``direct`` pipeline (see the module docstring)."""

    subpixel: float = D435.subpixel
    baseline: float = D435.baseline
    focal_px: float = D435.depth.fx
    rms_factor: float = 1.0
    min_depth: float = 0.105
    max_depth: float = D435.max_depth
    dropout: float = 0.005
    edge_jump: float = 0.004
    edge_dropout: float = 0.5
    rgb_sigma: float = 2.0

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Axial standard deviation (m) at depth ``z`` (m)."""
        return self.rms_factor * self.subpixel * np.asarray(z) ** 2 / (self.focal_px * self.baseline)

    @classmethod
    def from_profile(cls, cam: CameraErrors) -> DepthNoise:
        """The direct pipeline's noise of a :class:`autosurg.sim.realism.CameraErrors`."""
        return cls(
            subpixel=cam.subpixel,
            rms_factor=cam.rms_factor,
            min_depth=D435.depth_range(cam.disparity_shift_px)[0] if cam.min_depth_m is None else cam.min_depth_m,
            max_depth=D435.depth_range(cam.disparity_shift_px)[1],
            dropout=cam.dropout,
            edge_jump=cam.edge_jump_mm * 1e-3,
            edge_dropout=cam.edge_hole_prob,
            rgb_sigma=cam.rgb_noise,
        )


#: No noise, no dropout (still the 0.105 m minimum depth): for ground-truth comparisons.
NO_NOISE = DepthNoise(subpixel=0.0, dropout=0.0, edge_dropout=0.0, rgb_sigma=0.0)


def apply_noise(
    rgb: np.ndarray, depth: np.ndarray, noise: DepthNoise, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Noisy copies of an ideal frame (direct pipeline): rgb (H, W, 3) uint8, depth (H, W)
    float32 metres. float32 draws and random numbers only where needed keep this at a few ms."""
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
    if noise.subpixel > 0 and noise.rms_factor > 0:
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


class _GLState(NamedTuple):
    """A camera's offscreen rendering state: its EGL context, MuJoCo's render context, scene and options."""

    ctx: mujoco.GLContext
    con: mujoco.MjrContext
    scn: mujoco.MjvScene
    opt: mujoco.MjvOption


class _View:
    """One MuJoCo camera rendered offscreen (EGL) or by ray casting."""

    def __init__(self, world: CameraWorld, name: str, K: CameraIntrinsics) -> None:
        self.world, self.name, self.K = world, name, K
        self.cam_id = world.model.camera(name).id
        self.rays = pixel_rays(K)
        self.rgb = np.empty((K.height, K.width, 3), dtype=np.uint8)
        self.zbuf = np.empty((K.height, K.width), dtype=np.float32)
        self.rect = mujoco.MjrRect(0, 0, K.width, K.height)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = self.cam_id

    def T_world_view(self) -> np.ndarray:
        """True pose of this camera (OpenCV optical frame) from MuJoCo."""
        d = self.world.data
        T = np.eye(4)
        T[:3, :3] = d.cam_xmat[self.cam_id].reshape(3, 3)
        T[:3, 3] = d.cam_xpos[self.cam_id]
        T[:3, 1:3] *= -1.0
        return T

    def _gl_render(self, gl: _GLState, colour: bool, depth: bool, update: bool) -> None:
        """Render this camera into its colour and/or depth buffer; ``update`` False reuses the
        scene's geometry of the previous pass (same physics state) and only moves the camera."""
        m, d = self.world.model, self.world.data
        if update:
            mujoco.mjv_updateScene(m, d, gl.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, gl.scn)
        else:
            mujoco.mjv_updateCamera(m, d, self.cam, gl.scn)
        mujoco.mjr_render(self.rect, gl.scn, gl.con)
        mujoco.mjr_readPixels(self.rgb if colour else None, self.zbuf if depth else None, self.rect, gl.con)

    def _gl_depth(self) -> np.ndarray:
        """The depth buffer of the last render, linearised to metres (0 where no return)."""
        m = self.world.model
        near, far = m.vis.map.znear * m.stat.extent, m.vis.map.zfar * m.stat.extent
        zbuf = np.flipud(self.zbuf)
        # linearise the depth buffer (float32 is ample: 1e-7 relative, 20 nm at 0.2 m)
        z = np.float32(near) / (np.float32(1.0) - zbuf * np.float32(1.0 - near / far))
        z[zbuf >= 1.0] = 0.0  # background: no return
        return z

    def gl_colour_depth(self, gl: _GLState) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 m of this camera, rendered by GL."""
        self._gl_render(gl, colour=True, depth=True, update=True)
        return np.flipud(self.rgb).copy(), self._gl_depth()

    def gl_colour(self, gl: _GLState) -> np.ndarray:
        """RGB (H, W, 3) uint8 of this camera, rendered by GL."""
        self._gl_render(gl, colour=True, depth=False, update=True)
        return np.flipud(self.rgb).copy()

    def gl_depth(self, gl: _GLState, update: bool = True) -> np.ndarray:
        """Depth (H, W) float32 m of this camera, rendered by GL (``update``: see :meth:`_gl_render`)."""
        self._gl_render(gl, colour=False, depth=True, update=update)
        return self._gl_depth()

    def raycast(self) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.world.model, self.world.data
        K = self.K
        T = self.T_world_view()
        rays = (self.rays.reshape(-1, 3) @ T[:3, :3].T).copy()
        n = rays.shape[0]
        geomid = np.empty(n, dtype=np.int32)
        dist = np.empty(n, dtype=np.float64)
        normal = np.empty(3 * n, dtype=np.float64)
        group = np.array(_GEOM_GROUPS, dtype=np.uint8)
        mujoco.mj_multiRay(m, d, T[:3, 3].astype(np.float64), rays.ravel(), group, 1, -1, geomid, dist, normal, n, 5.0)
        hit = (geomid >= 0) & (dist > 0)
        depth = np.where(hit, dist * self.rays.reshape(-1, 3)[:, 2], 0.0)
        lambert = np.clip(-np.sum(normal.reshape(-1, 3) * rays, axis=1), 0.0, 1.0)  # head light along the ray
        base = m.geom_rgba[np.where(hit, geomid, 0), :3]
        rgb = np.where(hit[:, None], base * (0.45 + 0.5 * lambert[:, None]), 0.0)
        rgb = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return rgb.reshape(K.height, K.width, 3), depth.reshape(K.height, K.width).astype(np.float32)


class SimCamera:
    """The endoscope's D435 on a :class:`autosurg.sim.world.SimWorld`.

    Parameters
    ----------
    world : SimWorld
    noise : DepthNoise, optional: forces the ``direct`` pipeline with this noise
        (:data:`NO_NOISE` for ideal frames); default: the world's error model
    seed : int, seeds the noise (recorded in :attr:`seed`)
    backend : "auto" (EGL, else ray cast), "egl" or "raycast"

    Attributes
    ----------
    intrinsics : CameraIntrinsics, the colour stream (640 x 480, 615 px)
    T_world_camera : array, shape (4, 4), the pose the system believes (OpenCV optical frame
        to world): nominal until a calibration assigns its estimate
    pipeline : "direct" or "stereo"
    backend : the renderer in use
    """

    def __init__(
        self, world: CameraWorld, noise: DepthNoise | None = None, seed: int = 0, backend: str = "auto"
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"Expected a camera backend in {BACKENDS}, got {backend!r}.")
        self.world = world
        profile = world.realism.camera
        self.pipeline = "direct" if noise is not None else profile.model
        self.noise = noise if noise is not None else DepthNoise.from_profile(profile)
        self.camera_errors = profile
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.intrinsics: CameraIntrinsics = world.layout.intrinsics
        self.T_world_camera: np.ndarray = world.layout.T_world_camera.copy()
        self.frames_captured = 0
        self.frames_dropped = 0
        self._colour = _View(world, "endoscope", self.intrinsics)
        self._depth = _View(world, "endoscope_depth", D435.depth) if self.pipeline == "stereo" else None
        if self._depth is not None:
            self._register = Registration(D435.depth, self.intrinsics, D435.T_colour_depth)
            self._depth_bank = NoiseBank((D435.depth.height, D435.depth.width), self.rng, profile.correlation_px)
            self._rgb_bank = (
                NoiseBank((self.intrinsics.height, self.intrinsics.width, 3), self.rng)
                if profile.rgb_noise > 0
                else None
            )
        self._gl: _GLState | None = None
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
        ctx = mujoco.GLContext(m.vis.global_.offwidth, m.vis.global_.offheight)
        ctx.make_current()
        con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        scn = mujoco.MjvScene(m, maxgeom=4000)
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = _GEOM_GROUPS
        opt.sitegroup[:] = 0
        self._gl = _GLState(ctx, con, scn, opt)

    def close(self) -> None:
        """Free the GL resources (in this camera's own context: freeing them while another
        camera's context is current would delete that camera's buffers)."""
        if self._gl is not None:
            gl, self._gl = self._gl, None
            gl.ctx.make_current()
            gl.con.free()
            gl.ctx.free()

    def __del__(self) -> None:
        # a finaliser must not raise (at interpreter exit the GL library may already be unloaded,
        # and module globals such as contextlib may already be None: hence no context manager)
        try:  # noqa: SIM105 - see above
            self.close()
        except Exception:
            pass

    def _current_gl(self) -> _GLState:
        """The GL state of the ``egl`` backend, its context made current."""
        if self._gl is None:
            raise RuntimeError("Expected an open camera: close() has freed its GL context.")
        self._gl.ctx.make_current()
        return self._gl

    # ------------------------------------------------------------------ rendering
    def _views(self) -> tuple[np.ndarray, np.ndarray]:
        """Ideal colour (colour camera) and depth (colour camera, or depth sensor for the
        stereo pipeline)."""
        if self.backend == "egl":
            gl = self._current_gl()
            if self._depth is None:
                return self._colour.gl_colour_depth(gl)
            rgb = self._colour.gl_colour(gl)
            return rgb, self._depth.gl_depth(gl, update=False)
        rgb, z = self._colour.raycast()
        return (rgb, z) if self._depth is None else (rgb, self._depth.raycast()[1])

    def _hidden_rings(self) -> tuple[list[int], np.ndarray]:
        """Hide the rings an occlusion fault hides: their geom ids and the groups to restore."""
        w = self.world
        hidden = [g for c in w.occluded_rings() for g in w.ring_geom_ids(c)]
        saved = w.model.geom_group[hidden].copy()
        w.model.geom_group[hidden] = HIDDEN_GROUP
        return hidden, saved

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Ideal (noise-free) RGB (H, W, 3) uint8 and depth (H, W) float32 metres at the
        colour camera, with the rings occluded by faults hidden; ignores frame drops. (The
        stereo pipeline's depth sensor image: :meth:`render_depth_sensor`.)"""
        hidden, saved = self._hidden_rings()
        try:
            if self.backend == "egl":
                return self._colour.gl_colour_depth(self._current_gl())
            return self._colour.raycast()
        finally:
            self.world.model.geom_group[hidden] = saved

    def render_depth_sensor(self) -> np.ndarray:
        """Ideal depth (848 x 480) float32 m of the depth sensor (stereo pipeline only)."""
        if self._depth is None:
            raise ValueError("Expected a camera with the stereo pipeline (realism camera.model: stereo).")
        hidden, saved = self._hidden_rings()
        try:
            if self.backend == "egl":
                return self._depth.gl_depth(self._current_gl())
            return self._depth.raycast()[1]
        finally:
            self.world.model.geom_group[hidden] = saved

    def ring_visibility(self, ring: str) -> float:
        """Ground truth, for measuring perception: the fraction of ``ring``'s camera-facing
        surface that this camera sees now (:func:`autosurg.sim.visibility.ring_visible_fraction`),
        in the colour image and, with the stereo pipeline, also in the depth sensor's (a ring
        in the depth sensor's shadow has no depth); 0 while an occlusion fault hides it."""
        from .visibility import ring_visible_fraction

        w = self.world
        if ring in w.occluded_rings():
            return 0.0
        T_ring, geoms = w.ring_transform(ring), set(w.ring_geom_ids(ring))
        group = np.array(_GEOM_GROUPS, dtype=np.uint8)
        views = [self._colour] if self._depth is None else [self._colour, self._depth]
        return min(ring_visible_fraction(w.model, w.data, T_ring, geoms, v.T_world_view(), v.K, group) for v in views)

    def T_world_colour_camera(self) -> np.ndarray:
        """Ground truth: the colour camera's pose (4, 4), OpenCV optical frame (the system
        believes :attr:`T_world_camera`)."""
        return self._colour.T_world_view()

    def T_world_depth_sensor(self) -> np.ndarray:
        """Ground truth: the depth sensor's pose (4, 4), OpenCV optical frame."""
        view = self._depth or _View(self.world, "endoscope_depth", D435.depth)
        return view.T_world_view()

    # ------------------------------------------------------------------ protocol
    def capture(self) -> RGBDFrame | None:
        """The current view through the error model, or None when a fault drops it."""
        self.frames_captured += 1
        t = self.world.time
        if self.world.frame_dropped(t):
            self.frames_dropped += 1
            return None
        hidden, saved = self._hidden_rings()
        try:
            rgb, depth = self._views()
        finally:
            self.world.model.geom_group[hidden] = saved
        if self._depth is None:
            rgb, depth = apply_noise(rgb, depth, self.noise, self.rng)
            return RGBDFrame(rgb=rgb, depth=depth, timestamp=t)
        e = self.camera_errors
        sensed = stereo_depth(depth, D435, e, self.rng, self._depth_bank, min_depth=e.min_depth_m)
        registered = self._register(sensed)
        noise = self._rgb_bank.draw(self.rng) if self._rgb_bank is not None else None
        rgb = colour_errors(rgb, self.world.errors.lighting(t), noise, e.rgb_noise)
        return RGBDFrame(rgb=rgb, depth=registered, timestamp=t)

    def point_cloud(self, frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray]:
        """World-frame points (N, 3) and their RGB colours (N, 3) in [0, 1] for the pixels of
        ``frame`` with depth, through :attr:`T_world_camera` (pixels without a return are
        left out)."""
        pts, idx = backproject(frame.depth, self.intrinsics, self.T_world_camera)
        colours = frame.rgb.reshape(-1, 3)[idx].astype(np.float64) / 255.0
        return pts, colours

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """Pixel coordinates (N, 2) (u, v) of world points (N, 3) through :attr:`T_world_camera`."""
        T = np.linalg.inv(self.T_world_camera)
        pc = np.asarray(points_world, float) @ T[:3, :3].T + T[:3, 3]
        K = self.intrinsics
        return np.column_stack([K.fx * pc[:, 0] / pc[:, 2] + K.cx, K.fy * pc[:, 1] / pc[:, 2] + K.cy])


__all__ = ["BACKENDS", "CameraWorld", "DepthNoise", "NO_NOISE", "SimCamera", "apply_noise", "backproject", "pixel_rays"]

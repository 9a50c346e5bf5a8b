"""The camera: ring points lie on the ring's surface within the noise model; the EGL and
ray-cast renderers agree; the D435 limits; the DepthCamera protocol."""

import numpy as np
import pytest

from autosurg.interfaces import DepthCamera
from autosurg.sim import SimWorld
from autosurg.sim.camera import NO_NOISE, DepthNoise
from autosurg.sim.world import core_circle_distance
from autosurg.world import load_scenario
from autosurg.world.scene import PEG_HEIGHT, RING_TUBE_RADIUS


@pytest.fixture(scope="module")
def world():
    return SimWorld(load_scenario("c"))


def _torus_residuals(world, cam, frame, colour="red"):
    pts, col = cam.point_cloud(frame)
    T = world.ring_transform(colour)
    near = np.linalg.norm(pts - T[:3, 3], axis=1) < 0.012
    red = (col[:, 0] > 0.4) & (col[:, 1] < 0.3) & (col[:, 2] < 0.3)
    sel = pts[near & red]
    return np.array([core_circle_distance(p, T) for p in sel]) - RING_TUBE_RADIUS


@pytest.mark.parametrize("backend", ["egl", "raycast"])
def test_ring_points_on_ring_surface_noise_free(world, backend):
    cam = world.camera(noise=NO_NOISE, backend=backend)
    assert isinstance(cam, DepthCamera)
    res = _torus_residuals(world, cam, cam.capture())
    assert res.size > 500
    # 16 capsules approximate the torus: chord sagitta R (1 - cos(pi/16)) = 0.13 mm
    assert np.abs(res).max() < 2.5e-4
    cam.close() if hasattr(cam, "close") else None


def test_ring_points_within_noise_model(world):
    noise = DepthNoise()
    cam = world.camera(noise=noise, seed=5)
    frame = cam.capture()
    res = _torus_residuals(world, cam, frame)
    z = np.linalg.inv(cam.T_world_camera) @ np.append(world.ring_transform("red")[:3, 3], 1.0)
    sigma = float(noise.sigma(z[2]))
    # noise is along the ray; the surface residual is at most the axial error (plus the sagitta)
    assert res.size > 400
    assert np.sqrt(np.mean(res**2)) < sigma + 1.5e-4
    assert np.abs(res).max() < 5 * sigma + 2.5e-4
    assert 0.97 < np.mean(frame.depth > 0) < 0.995  # dropout and edge dropout


def test_egl_and_raycast_agree(world):
    egl, ray = world.camera(noise=NO_NOISE, backend="egl"), world.camera(noise=NO_NOISE, backend="raycast")
    d1, d2 = egl.render()[1], ray.render()[1]
    both = (d1 > 0) & (d2 > 0)
    diff = np.abs(d1 - d2)[both]
    assert both.mean() > 0.99
    assert np.median(diff) < 2e-5 and np.mean(diff < 5e-4) > 0.99  # only silhouette pixels differ


def test_minimum_depth_and_board_depth(world):
    cam = world.camera(noise=NO_NOISE, backend="raycast")
    frame = cam.capture()
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.shape == (480, 640) and frame.depth.dtype == np.float32
    d = frame.depth[frame.depth > 0]
    assert d.min() >= 0.105
    # the board centre is at the principal point, 0.2025 m away
    np.testing.assert_allclose(frame.depth[240, 320], np.hypot(0.07, 0.19), atol=5e-4)
    u, v = cam.project(np.array([[0.0, 0.0, 0.0]]))[0]
    assert abs(u - 319.5) < 1e-6 and abs(v - 239.5) < 1e-6


def test_all_pegs_in_view(world):
    cam = world.camera(noise=NO_NOISE, backend="raycast")
    tops = np.array([[x, y, PEG_HEIGHT] for x, y in world.scenario.pegs.values()])
    uv = cam.project(tops)
    assert np.all((uv[:, 0] > 0) & (uv[:, 0] < 639) & (uv[:, 1] > 0) & (uv[:, 1] < 479))


def test_a_closed_egl_camera_refuses_to_render_with_a_sentence(world):
    cam = world.camera(noise=NO_NOISE, backend="egl")
    assert cam.render()[1].max() > 0  # renders while open
    cam.close()
    cam.close()  # closing twice is harmless
    with pytest.raises(RuntimeError, match="close"):
        cam.render()
    with pytest.raises(RuntimeError, match="close"):
        cam.capture()

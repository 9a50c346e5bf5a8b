"""Report frames: the perceived rings are drawn where the renderer shows them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from autosurg.execution.frames import _rim, annotate_frame, project
from autosurg.sim import SimWorld
from autosurg.world import load_scenario


def test_a_ring_drawn_from_its_true_pose_lies_on_the_rendered_ring():
    world = SimWorld(load_scenario("c"), seed=0)
    cam = world.camera()
    try:
        rgb, _ = cam.render()
        T = world.ring_transform("red")
        centre, normal = T[:3, 3], T[:3, 2]
        K = cam.intrinsics.matrix()
        uv = np.round(project(_rim(centre, normal), K, cam.T_world_camera)).astype(int)
        # the renderer's own projection is the independent reference: red pixels on the rim
        img = rgb.astype(int)
        red = (img[..., 0] > 120) & (img[..., 1] < 80) & (img[..., 2] < 80)
        near = [red[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3].any() for u, v in uv]
        assert np.mean(near) > 0.8
        sighting = SimpleNamespace(centre=centre, normal=normal)
        out = annotate_frame(rgb, K, cam.T_world_camera, {"red": sighting}, 1.5, "initial scene")
        assert out.shape == rgb.shape and out.dtype == np.uint8
        changed = np.any(out != rgb, axis=-1)
        assert np.mean([changed[v, u] for u, v in uv]) > 0.9  # the outline is on the rim
        assert changed[:18].any() and not changed[40:, :5].any()  # banner on top; far pixels untouched
    finally:
        cam.close()


def test_points_behind_the_camera_are_not_projected():
    T = np.eye(4)
    uv = project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]), np.diag([500.0, 500.0, 1.0]), T)
    assert np.isnan(uv[0]).all() and np.allclose(uv[1], [0.0, 0.0])

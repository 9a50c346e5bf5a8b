"""Ground-truth ring visibility (the detection figures' classes): the ray-cast fraction agrees
with an independent measure from the rendered depth image, a ring half out of the image is
half visible, a ring hidden by a fault or parked out of view is not visible."""

import math

import numpy as np
import pytest

from autosurg.sim import SimWorld
from autosurg.sim.camera import NO_NOISE
from autosurg.world import parse_scenario
from autosurg.world.scene import RING_MAJOR_RADIUS

SCENE = """\
arms: {psm1: left, psm2: right}
rings:
  red: {base: [0.02, -0.01]}
  blue: {base: [-0.04, 0.0]}
  green: hidden
"""


@pytest.fixture(scope="module")
def world() -> SimWorld:
    return SimWorld(parse_scenario(SCENE, source="visibility test"), realism="dvrk")


def _depth_image_fraction(world: SimWorld, cam, ring: str, samples: int = 48) -> float:
    """The independent measure: core-circle points inside the image whose depth, in the
    ideal rendered depth image, is the ring's own (within 3 mm: the tube's near surface lies up to its radius, 1.5 mm,
    in front of the core circle along the ray), not something nearer."""
    _, depth = cam.render()
    K, T = cam.intrinsics, world.ring_transform(ring)
    V = np.linalg.inv(cam.T_world_colour_camera())  # the true pose: ground truth on both sides
    seen = 0
    for k in range(samples):
        a = 2 * math.pi * k / samples
        p = T[:3, 3] + T[:3, :3] @ np.array([RING_MAJOR_RADIUS * math.cos(a), RING_MAJOR_RADIUS * math.sin(a), 0.0])
        pc = V[:3, :3] @ p + V[:3, 3]
        u, v = round(K.fx * pc[0] / pc[2] + K.cx), round(K.fy * pc[1] / pc[2] + K.cy)
        if 0 <= u < K.width and 0 <= v < K.height:
            seen += abs(float(depth[v, u]) - pc[2]) < 3e-3
    return seen / samples


def test_visibility_agrees_with_the_rendered_depth(world: SimWorld) -> None:
    cam = world.camera(noise=NO_NOISE)  # colour view only, as the depth-image measure
    for ring in ("red", "blue"):
        v = cam.ring_visibility(ring)
        assert v > 0.9
        assert v == pytest.approx(_depth_image_fraction(world, cam, ring), abs=0.1)
    stereo = world.camera()
    assert stereo.pipeline == "stereo" and stereo.ring_visibility("red") > 0.9


def test_a_ring_half_out_of_the_image_is_half_visible(world: SimWorld) -> None:
    cam = world.camera(noise=NO_NOISE)
    K, T_view = cam.intrinsics, cam.T_world_colour_camera()
    # the board point seen at the image's right edge, mid height
    ray = T_view[:3, :3] @ np.array([(K.width - K.cx) / K.fx, (K.height / 2 - K.cy) / K.fy, 1.0])
    height = world.ring_transform("red")[2, 3]
    s = (height - T_view[2, 3]) / ray[2]
    edge = T_view[:3, 3] + s * ray
    world._set_ring_pose("red", edge)  # moved by hand for the test (no public API moves a ring)
    v = cam.ring_visibility("red")
    assert 0.35 < v < 0.65
    assert v == pytest.approx(_depth_image_fraction(world, cam, "red"), abs=0.1)


def test_hidden_and_parked_rings_are_not_visible(world: SimWorld) -> None:
    cam = world.camera()
    assert cam.ring_visibility("green") == 0.0  # parked out of view until placed


def test_a_ring_on_a_peg_counts_as_fully_visible() -> None:
    from autosurg.campaign.metrics import FULLY_VISIBLE

    sc = parse_scenario("arms: {psm1: left, psm2: right}\nrings:\n  red: {peg: grey1}\n", source="visibility test")
    w = SimWorld(sc)
    w.settle(max_time=1.0)
    cam = w.camera(noise=NO_NOISE)
    v = cam.ring_visibility("red")
    assert FULLY_VISIBLE <= v < 1.0  # the peg hides a little of it
    assert v == pytest.approx(_depth_image_fraction(w, cam, "red"), abs=0.1)

"""The pipeline on frames of the MuJoCo simulator's D435-like camera, against its ground truth."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from autosurg.perception import Vision
from autosurg.sim.world import SimWorld
from autosurg.world import Pose, parse_scenario

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _scenario(rings):
    return parse_scenario(yaml.safe_dump({"name": "perception-test", "rings": rings}))


def _observe(world, seed=0):
    cam = world.camera(seed=seed)
    clouds = []
    for _ in range(20):  # a dropped frame is retried (budget 20)
        frame = cam.capture()
        if frame is not None:
            clouds.append(cam.point_cloud(frame))
        if len(clouds) == 2:
            break
    vision = Vision(seed=seed, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=world.scenario.pegs)
    vision.process(*clouds[0])
    return vision.process(*clouds[1])


def _assert_matches(world, res, colour, centre_mm=1.0, normal_deg=3.0):
    obs = res.rings[colour]
    assert obs.retrieved, (colour, obs.reason)
    T = world.ring_transform(colour)
    assert np.linalg.norm(obs.centre - T[:3, 3]) * 1e3 < centre_mm, colour
    angle = np.degrees(np.arccos(np.clip(abs(obs.normal @ T[:3, 2]), 0, 1)))
    assert angle < normal_deg, colour


def test_rings_on_the_base_and_on_pegs_and_a_hidden_one():
    world = SimWorld(
        _scenario(
            {"red": {"peg": "red"}, "blue": {"peg": "grey3"}, "green": {"base": [-0.02, 0.0]}, "yellow": "hidden"}
        ),
        seed=1,
    )
    world.settle()
    res = _observe(world, 1)
    assert res.ok, res.message
    for colour in ("red", "blue", "green"):
        _assert_matches(world, res, colour)
    assert not res.rings["yellow"].retrieved and res.rings["yellow"].centre is None
    # the yellow peg is in view and is not reported as the (hidden) yellow ring
    assert "yellow" in res.pegs
    for name, (x, y) in world.scenario.pegs.items():
        assert np.linalg.norm(res.pegs[name].position[:2] - (x, y)) < 5e-4, name


def test_tilted_ring_held_by_an_arm():
    world = SimWorld(_scenario({"green": {"hand": "psm2"}}), seed=2)
    world.settle()
    arm = world.arms["psm2"]
    pose = arm.measured_pose()
    T = pose.as_matrix()
    T[:3, :3] = Rotation.from_euler("y", 30, degrees=True).as_matrix() @ T[:3, :3]
    arm.servo_pose(Pose.from_matrix(T))
    world.step(1.0)
    normal = world.ring_transform("green")[:3, 2]
    assert np.degrees(np.arccos(abs(normal[2]))) > 20  # the ring really is tilted
    res = _observe(world, 2)
    _assert_matches(world, res, "green")


def test_scenario_a_ring_on_a_grey_peg_and_ring_on_base():
    from autosurg.world import load_scenario

    world = SimWorld(load_scenario("a"), seed=3)
    world.settle()
    res = _observe(world, 3)
    _assert_matches(world, res, "red")
    _assert_matches(world, res, "yellow")
    assert res.retrieved() == ["red", "yellow"]

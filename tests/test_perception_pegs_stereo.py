"""Pegs under the stereo depth model (issue 12): every peg found, where the simulator has it.

Under ``dvrk`` the right imager's occlusion band left of PSM2's shaft (8-12 cm from the
camera at its home pose) covers the green peg: no depth return on it, so a depth-only peg
detector misses it (the old code, in 8 of 10 random benchmark episodes with a green ring).
The colour image still shows it (:mod:`autosurg.perception.peg_image`).

The camera pose is the true one (``world.camera_transform()``), so the errors measure
perception, not the hand-eye calibration (``autosurg perceive`` adds the calibration's ~2 mm).
Bound: 3 sigma of the dvrk depth noise at the farthest peg (0.22 m from the camera):
3 x rms_factor x Intel's z^2 s / (f B) = 3 x 0.36 mm = 1.09 mm.
Cases: ``complete`` (all rings on the base), a random scene with a green ring on the green
peg (the ring and peg merge into one colour blob), one with a ring held in front of the
green peg's foot (an occluder); seeds 0 and 1 (different white balance and noise). Under
``harsh``, scenes 101 and 102 (every grey peg missed before: a white-balance tint gave them
saturation 0.25, above the grey class) and, under ``dvrk``, scene 116 (grey4's depth broken into
pieces shorter than a third of the peg). Left out: scenes with other peg layouts (the shaft's
band then falls elsewhere; the detector is the same), and scenes where a peg is hidden from the
colour camera too (behind an instrument at its home pose: then no frame shows it).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from autosurg.campaign import random_scenario
from autosurg.interfaces import D435
from autosurg.perception import CameraImage, Vision
from autosurg.sim.realism import load_realism
from autosurg.sim.world import SimWorld
from autosurg.world import load_scenario

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _peg_truth(world) -> dict[str, np.ndarray]:
    m, d = world.model, world.data
    out = {}
    for name in world.scenario.pegs:
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"peg_{name}")
        out[name] = d.geom_xpos[gid][:2].copy()
    return out


def _pegs(scenario, seed: int, realism: str):
    world = SimWorld(scenario, seed=seed, realism=realism)
    cam = world.camera(seed=seed)
    cam.T_world_camera = world.camera_transform()  # the true pose (see the module docstring)
    world.settle()
    frame = None
    for _ in range(20):  # a dropped frame is retried (budget 20)
        frame = cam.capture()
        if frame is not None:
            break
    assert frame is not None
    pts, cols = cam.point_cloud(frame)
    vision = Vision(seed=seed, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=scenario.pegs)
    res = vision.process(
        pts, cols, image=CameraImage(frame.rgb, frame.depth, cam.intrinsics.matrix(), cam.T_world_camera)
    )
    truth = _peg_truth(world)
    cam.close()
    return res, truth


def _bound_mm(realism: str) -> float:
    profile = load_realism(realism)
    return 3.0 * float(D435.depth_rms(0.22)) * profile.camera.rms_factor * 1e3


@pytest.mark.parametrize(
    "case,seed,realism",
    [
        ("complete", 0, "dvrk"),
        (1, 1, "dvrk"),
        (3, 0, "dvrk"),
        (3, 1, "dvrk"),
        (116, 116, "dvrk"),
        (101, 101, "harsh"),
        (102, 102, "harsh"),
    ],
)
def test_all_pegs_found_under_stereo_depth(case, seed, realism):
    scenario = load_scenario("complete") if case == "complete" else random_scenario(case)
    res, truth = _pegs(scenario, seed, realism)
    assert res.ok, res.message
    assert sorted(res.pegs) == sorted(truth), f"missing {sorted(set(truth) - set(res.pegs))}"
    bound = _bound_mm(realism)
    for name, peg in res.pegs.items():
        err = np.linalg.norm(peg.position[:2] - truth[name]) * 1e3
        assert err < bound, (name, peg.source, err, bound)


def test_ideal_pegs_unchanged():
    scenario = load_scenario("complete")
    res, truth = _pegs(scenario, 0, "ideal")
    assert sorted(res.pegs) == sorted(truth)
    assert all(p.source == "depth" for p in res.pegs.values())  # the colour image is not needed there
    for name, peg in res.pegs.items():
        assert np.linalg.norm(peg.position[:2] - truth[name]) * 1e3 < 0.5, name


def test_a_peg_missing_from_the_first_frame_is_found_when_looked_for_again():
    """The first frame's cloud lacks the green peg (its points and pixels cut out, as behind an
    instrument); after ``seek_missing_pegs`` the next, whole frame adds it where the simulator
    has it, and leaves the pegs already known as they were."""
    scenario = load_scenario("complete")
    world = SimWorld(scenario, seed=0, realism="dvrk")
    cam = world.camera(seed=0)
    cam.T_world_camera = world.camera_transform()
    world.settle()
    frame = next(f for f in (cam.capture() for _ in range(20)) if f is not None)
    pts, cols = cam.point_cloud(frame)
    truth = _peg_truth(world)
    gx, gy = truth["green"]
    hide = np.hypot(pts[:, 0] - gx, pts[:, 1] - gy) < 0.012
    vision = Vision(seed=0, viewpoint=cam.T_world_camera[:3, 3], expected_pegs=scenario.pegs)
    res = vision.process(pts[~hide], cols[~hide])  # no image: the colour fallback cannot find it
    assert res.ok and "green" not in res.pegs and len(res.pegs) == len(truth) - 1
    before = {k: v.position.copy() for k, v in res.pegs.items()}
    image = CameraImage(frame.rgb, frame.depth, cam.intrinsics.matrix(), cam.T_world_camera)
    res2 = vision.process(pts, cols, image=image)  # not asked: the scene is not searched again
    assert "green" not in res2.pegs
    vision.seek_missing_pegs()
    res3 = vision.process(pts, cols, image=image)
    cam.close()
    assert sorted(res3.pegs) == sorted(truth)
    assert np.linalg.norm(res3.pegs["green"].position[:2] - truth["green"]) * 1e3 < _bound_mm("dvrk")
    assert all(np.array_equal(res3.pegs[k].position, v) for k, v in before.items())

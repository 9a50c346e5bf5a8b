"""Hand-eye calibration in the MuJoCo scene: the target carried by PSM1, seen by the sim
camera, solved from frames and measured tool poses, scored against the simulator's camera."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from autosurg.bench.handeye_sim import SIM_TARGET, calibration_poses, move_and_settle, run_sim_calibration
from autosurg.perception.handeye import calibrate_from_views, camera_points, target_centres, target_pose
from autosurg.sim import SimWorld
from autosurg.sim.model import CALIBRATION_TARGET_SPHERES
from autosurg.world import InputError, load_scenario


@pytest.fixture(scope="module")
def calibration():
    """One seeded calibration of 10 views with the D435-like camera noise."""
    return run_sim_calibration(10, seed=5)


def test_target_is_rigid_on_the_tool_and_does_not_touch_the_scene():
    scenario = load_scenario("a")
    world = SimWorld(scenario, calibration_target=True)
    plain = SimWorld(scenario)
    assert plain.calibration_sphere_centres() == {} and world.calibration_arm == "psm1"
    T = calibration_poses(world, 1, seed=0)[0]
    assert move_and_settle(world, "psm1", T)
    move_and_settle(plain, "psm1", T)
    # MuJoCo's sphere geoms against the offsets placed by our own forward kinematics (1 um:
    # MuJoCo's geom poses are those of the last physics step's start, qpos is after it)
    tip = world.arms["psm1"].measured_pose().as_matrix()
    for colour, offset in CALIBRATION_TARGET_SPHERES.items():
        expected = tip[:3, :3] @ np.array(offset) + tip[:3, 3]
        np.testing.assert_allclose(world.calibration_sphere_centres()[colour], expected, atol=1e-6)
    # visual only: no contacts, and the rings move exactly as in the scene without the target
    m = world.model
    for colour in CALIBRATION_TARGET_SPHERES:
        g = m.geom(f"psm1_calib_{colour}").id
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
    for colour in scenario.rings:
        np.testing.assert_allclose(world.ring_transform(colour), plain.ring_transform(colour), atol=1e-9)
    np.testing.assert_allclose(world.camera_transform(), world.layout.T_world_camera, atol=1e-9)


def test_spheres_are_found_at_their_true_centres_and_rings_are_not_taken_for_them():
    world = SimWorld(load_scenario("a"), calibration_target=True, seed=2)
    cam = world.camera(seed=2)
    Tinv = np.linalg.inv(world.camera_transform())
    move_and_settle(world, "psm1", calibration_poses(world, 1, seed=3)[0])
    pts, cols = camera_points(cam.capture(), cam.intrinsics)
    found = target_centres(pts, cols, target=SIM_TARGET)
    assert len(found) >= 3
    truth = world.calibration_sphere_centres()
    for colour, c in found.items():
        assert np.linalg.norm(c - (Tinv[:3, :3] @ truth[colour] + Tinv[:3, 3])) < 2e-4, colour
    # the same scene without the target: red/green/blue/yellow rings and pegs are in view,
    # and none of them passes for a sphere of the target
    plain = SimWorld(load_scenario("a"), seed=2)
    cam2 = plain.camera(seed=2)
    pts, cols = camera_points(cam2.capture(), cam2.intrinsics)
    assert target_pose(target_centres(pts, cols, target=SIM_TARGET), SIM_TARGET) is None
    cam.close()
    cam2.close()


def test_sim_calibration_recovers_the_camera_within_a_millimetre(calibration):
    res = calibration
    assert res.result.poses >= 10 and res.poses_commanded >= res.result.poses
    assert res.translation_error_mm < 1.0
    assert res.rotation_error_deg < 0.1
    assert res.mean_error_mm < 1.0
    # the target frame is the tool frame in the model: the estimated mounting is the identity
    assert res.target_mounting_error_mm < 0.2
    assert res.result.rms < 2e-4
    assert res.unsettled == 0


def test_too_few_usable_views_are_refused(calibration):
    views = calibration.views
    usable = [v for v in views if v[1] is not None][:9]
    with pytest.raises(InputError, match="at least 10 views"):
        calibrate_from_views(usable + [(usable[0][0], None)], calibration.intrinsics, SIM_TARGET)
    with pytest.raises(InputError, match=r"\(4, 4\)"):
        calibrate_from_views([(np.eye(3), views[0][1])], calibration.intrinsics, SIM_TARGET)


def test_perception_does_not_import_the_simulator():
    code = "import sys, autosurg.perception.handeye; print(any(m.startswith('autosurg.sim') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

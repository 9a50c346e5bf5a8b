"""Calibration at start in the simulator (profile ``dvrk``), checked against its ground truth.

One calibration (module fixture, about 10 s): both arms carry their targets, the driver runs
through the interfaces only; the tests then read the simulator's truth (``world.tool_tip``,
``world.camera_transform``, the hidden ``world.errors``) to judge it. Residuals are taken
in the frame perception reports rings in: a point the camera truly sees at ``p`` is reported
at ``D p``, ``D = T_world_camera(calibrated) T_world_camera(true)^-1``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from autosurg.bench.handeye_sim import SIM_TARGET
from autosurg.execution.arm_correction import ArmCorrection, CorrectedArm, psm_kinematics
from autosurg.execution.calibration import CalibrationFailed, calibrate_at_start
from autosurg.execution.calibration_motion import settle
from autosurg.execution.errors import RunFailure
from autosurg.sim import SimClock, SimWorld
from autosurg.sim.kinematics import IKError
from autosurg.sim.layout import ring_grasp_pose, tool_down_pose
from autosurg.sim.model import CALIBRATION_TARGET_SPHERES
from autosurg.world import InputError, Pose, load_scenario
from autosurg.world.scene import HANDOVER_POINT, RING_TUBE_RADIUS

#: The grasp's tolerances (README "Simulator": too high 0.77 mm, sideways 2.1 mm).
TOO_HIGH, SIDEWAYS = 0.77e-3, 2.1e-3


@pytest.fixture(scope="module")
def calibrated():
    world = SimWorld(load_scenario("a"), seed=1, realism="dvrk", calibration_target="both")
    camera = world.camera(seed=1)
    kin = psm_kinematics(world.layout.T_world_rcm)
    start = {a: world.true_joints(a) for a in world.arms}
    cal = calibrate_at_start(world.arms, camera, SimClock(world), kin, target=SIM_TARGET, seed=1)
    camera.close()
    world.remove_calibration_target()
    D = cal.T_world_camera @ np.linalg.inv(world.camera_transform())
    return world, camera, kin, cal, D, start


def _task_poses(arm: str) -> list[np.ndarray]:
    """Grasp poses of a flat ring on the arm's half, at least 29 mm from scenario a's pegs and
    rings, and the hand-over holds of ``arm``."""
    side = -1.0 if arm == "psm1" else 1.0
    poses = [
        tool_down_pose(np.array([side * x, y, RING_TUBE_RADIUS]), h)
        for x, y, h in ((0.045, 0.0, 0.3), (0.085, -0.005, 2.0), (0.015, -0.02, -1.2))
    ]
    c = np.asarray(HANDOVER_POINT, float)
    poses += [ring_grasp_pose(c, 0.0 if side > 0 else np.pi), ring_grasp_pose(c, np.pi / 2)]
    return poses


def _lift(T: np.ndarray) -> np.ndarray:
    U = T.copy()
    U[2, 3] += 0.015
    return U


def _in_calibrated_frame(D: np.ndarray, p: np.ndarray) -> np.ndarray:
    return D[:3, :3] @ p + D[:3, 3]


def test_calibration_takes_its_views_within_its_budget(calibrated):
    world, camera, kin, cal, D, start = calibrated
    assert cal.views == {"psm1": 12, "psm2": 12} and cal.unsettled == 0 and cal.plane is not None
    assert cal.sim_time_s < 10.0
    # the arms are back where they started, and the camera uses the calibrated pose
    for a, q in start.items():
        assert np.abs(world.true_joints(a) - q).max() < 2e-3
    np.testing.assert_array_equal(camera.T_world_camera, cal.T_world_camera)


def test_estimates_match_the_hidden_errors(calibrated):
    world, camera, kin, cal, D, start = calibrated
    s = cal.solution
    rcm_diff = []
    for a, c in s.arms.items():
        e = world.errors.arms[a]
        err = c.joint_offsets - e.joint_offsets
        assert np.all(np.abs(np.degrees(err[[0, 1, 3, 4, 5]])) < 0.3), np.degrees(err)
        assert abs(err[2]) < 0.3e-3
        assert abs(c.rcm_offset[2] - e.rcm_offset[2]) < 0.3e-3  # the board plane fixes heights
        rcm_diff.append(c.rcm_offset - e.rcm_offset)
        assert c.rms < 0.2e-3
    # horizontally the world is fixed only up to a shift shared by both arms and the camera
    assert np.linalg.norm(rcm_diff[0][:2] - rcm_diff[1][:2]) < 0.4e-3
    # board points are seen where they are, up to that shift
    board = np.array([[x, y, 0.0] for x in (-0.08, 0.0, 0.08) for y in (-0.05, 0.05)])
    moved = board @ D[:3, :3].T + D[:3, 3] - board
    assert np.abs(moved[:, 2]).max() < 0.2e-3
    assert np.abs(moved[:, :2] - np.mean(rcm_diff, axis=0)[:2]).max() < 0.4e-3


@pytest.mark.parametrize("arm", ["psm1", "psm2"])
def test_corrected_arm_lands_its_true_tip_within_the_grasp_tolerance_and_the_uncorrected_does_not(calibrated, arm):
    world, camera, kin, cal, D, start = calibrated
    corrected = cal.wrap(world.arms)
    clock = SimClock(world)
    for T in _task_poses(arm):
        results = {}
        for name, arms in (("corrected", corrected), ("uncorrected", world.arms)):
            settle(arms, {arm: _lift(T)}, clock)
            assert settle(arms, {arm: T}, clock)[arm]
            results[name] = _in_calibrated_frame(D, world.tool_tip(arm)[:3, 3]) - T[:3, 3]
            if name == "corrected":
                # the corrected belief agrees with the truth, the nominal one does not
                belief = corrected[arm].measured_pose().position
                assert np.linalg.norm(_in_calibrated_frame(D, world.tool_tip(arm)[:3, 3]) - belief) < 0.4e-3
        e, u = results["corrected"], results["uncorrected"]
        assert abs(e[2]) < TOO_HIGH / 2 and np.linalg.norm(e) < 0.5e-3, (arm, e)
        # uncorrected: the profile's 1-3 mm tip error (in this seed's calibrated frame, which
        # lies within 0.3 mm of the true one, checked below)
        assert np.linalg.norm(u) > TOO_HIGH, (arm, u)
    board = np.array([[x, y, 0.0] for x in (-0.08, 0.0, 0.08) for y in (-0.05, 0.05)])
    assert np.abs(board @ D[:3, :3].T + D[:3, 3] - board).max() < 0.3e-3
    settle(world.arms, {arm: world.home_pose(arm)}, clock)


def test_describe_is_plain_data_of_what_was_measured_and_changed(calibrated):
    world, camera, kin, cal, D, start = calibrated
    doc = json.loads(json.dumps(cal.describe()))
    m, ch = doc["measured"], doc["changed"]
    assert m["views"] == {"psm1": 12, "psm2": 12} and m["board_plane"] is True
    for a, c in cal.solution.arms.items():
        assert m["arms"][a]["residual_rms_mm"] == pytest.approx(c.rms * 1e3, abs=1e-4)
        assert m["arms"][a]["joint_offsets"]["insertion_mm"] == pytest.approx(c.joint_offsets[2] * 1e3, abs=1e-5)
        assert m["arms"][a]["expected_tip_sd_vertical_mm"]["max"] < TOO_HIGH / 3 * 1e3
    np.testing.assert_allclose(np.array(ch["camera_pose"]["T_world_camera"]), cal.T_world_camera, atol=1e-6)
    assert ch["corrections"] == ["psm1", "psm2"]


def test_out_of_reach_poses_raise_ik_errors_naming_the_arm(calibrated):
    world, camera, kin, cal, D, start = calibrated
    arm = cal.wrap(world.arms)["psm2"]
    with pytest.raises(IKError, match=r"psm2 \(calibrated\).*out of reach"):
        arm.servo_pose(Pose.from_matrix(tool_down_pose(np.array([0.09, 0.0, -0.2]))))
    with pytest.raises(InputError, match="does not report its joints"):
        CorrectedArm(
            object.__new__(type("Bare", (), {"name": "x"})), ArmCorrection("x", np.zeros(6), np.eye(4)), kin["psm1"]
        )


def test_an_arm_without_a_target_fails_the_calibration_in_one_sentence():
    world = SimWorld(load_scenario("a"), seed=4, realism="dvrk", calibration_target="psm1")
    camera = world.camera(seed=4)
    kin = psm_kinematics(world.layout.T_world_rcm)
    with pytest.raises(
        CalibrationFailed, match=r"saw the target of psm1 in \d+ and of psm2 in 0 of the \d+ poses"
    ) as exc:
        calibrate_at_start(
            world.arms, camera, SimClock(world), kin, target=SIM_TARGET, seed=4, views_per_arm=10, time_budget=1.5
        )
    camera.close()
    assert isinstance(exc.value, RunFailure) and exc.value.kind == "calibration"
    with pytest.raises(InputError, match="at least 10 views"):
        calibrate_at_start(world.arms, camera, SimClock(world), kin, target=SIM_TARGET, views_per_arm=3)
    with pytest.raises(InputError, match="kinematic model for each arm"):
        calibrate_at_start({"psm1": world.arms["psm1"]}, camera, SimClock(world), kin, target=SIM_TARGET)


def test_targets_on_both_arms_are_rigid_on_their_tools_and_come_off_one_at_a_time():
    world = SimWorld(load_scenario("a"), calibration_target="both")
    assert world.calibration_arms == ("psm1", "psm2") and world.calibration_arm == "psm1"
    assert SimWorld(load_scenario("a"), calibration_target=("psm2",)).calibration_arms == ("psm2",)
    assert SimWorld(load_scenario("a"), calibration_target=True).calibration_arms == ("psm1",)
    for a in world.calibration_arms:
        tip = world.tool_tip(a)
        for colour, offset in CALIBRATION_TARGET_SPHERES.items():
            np.testing.assert_allclose(
                world.calibration_sphere_centres(a)[colour], tip[:3, :3] @ offset + tip[:3, 3], atol=1e-6
            )
    hidden = world.model.geom_group.copy()
    world.remove_calibration_target("psm2")
    changed = np.flatnonzero(world.model.geom_group != hidden)
    assert len(changed) == 8 and all(
        world.model.geom(int(g)).name in ("", *(f"psm2_calib_{c}" for c in CALIBRATION_TARGET_SPHERES)) for g in changed
    )
    assert all(world.model.body_parentid[world.model.geom_bodyid[g]] >= 0 for g in changed)
    world.remove_calibration_target()
    assert len(np.flatnonzero(world.model.geom_group != hidden)) == 16
    with pytest.raises(ValueError, match="calibration target"):
        SimWorld(load_scenario("a"), calibration_target=("psm1", "psm3"))
    with pytest.raises(ValueError, match="Expected an arm"):
        world.remove_calibration_target("psm3")


def test_with_the_true_parameters_the_correction_lands_the_tip_whichever_way_the_joints_come():
    """The correction built from the simulator's hidden values (offsets, RCM, play): its
    inverse play operator against the simulator's own play (profile harsh: the largest)."""
    from autosurg.world import parse_scenario

    world = SimWorld(parse_scenario("rings:\n  red: hidden\n", default_name="empty"), seed=2, realism="harsh")
    clock = SimClock(world)
    kin = psm_kinematics(world.layout.T_world_rcm)
    arm = "psm2"
    e = world.errors.arms[arm]
    T_rcm = world.layout.T_world_rcm[arm].copy()
    T_rcm[:3, 3] += e.rcm_offset
    errors = {}
    for name, play in (("with play", e.backlash / 2), ("without", np.zeros(6))):
        corrected = {arm: CorrectedArm(world.arms[arm], ArmCorrection(arm, e.joint_offsets, T_rcm, play), kin[arm])}
        errs, beliefs = [], []
        for p, start in (
            ((0.05, 0.0, 0.01), (0.0, 0.0, 0.02)),
            ((0.05, 0.0, 0.01), (0.02, 0.02, -0.008)),
            ((0.03, -0.02, 0.02), (-0.02, -0.01, 0.015)),
            ((0.03, -0.02, 0.02), (0.015, 0.02, -0.01)),
        ):
            T = tool_down_pose(np.array(p), np.pi / 2)
            S = T.copy()
            S[:3, 3] += start  # approach from this side
            settle(corrected, {arm: S}, clock)
            settle(corrected, {arm: T}, clock)
            errs.append(np.linalg.norm(world.tool_tip(arm)[:3, 3] - T[:3, 3]))
            belief = np.mean([(clock.step(), corrected[arm].measured_pose().position)[1] for _ in range(16)], axis=0)
            beliefs.append(np.linalg.norm(world.tool_tip(arm)[:3, 3] - belief))
        errors[name] = (max(errs), max(beliefs))
    assert errors["with play"][0] < 0.03e-3 and errors["with play"][1] < 0.05e-3, errors
    assert errors["without"][0] > 0.08e-3, errors


def test_a_corrected_arm_reaches_what_its_commands_reach_and_not_what_the_nominal_model_does():
    """Near a joint limit the calibrated offset decides: a pose whose nominal solution has the
    wrist pitch 0.5 deg inside its limit needs a reading 0.5 deg outside it once a 1 deg
    offset is taken off; the corrected arm's reach check says so, as its command does (the
    episodes chose grasps by the nominal check, and the calibrated arm refused them)."""
    from autosurg.sim.kinematics import JOINT_LIMITS
    from autosurg.world import parse_scenario

    world = SimWorld(parse_scenario("rings:\n  red: hidden\n", default_name="empty"), seed=0, realism="ideal")
    kin = psm_kinematics(world.layout.T_world_rcm)["psm1"]
    q = np.array([0.1, 0.05, 0.13, 0.2, 0.0, 0.1])
    q[4] = JOINT_LIMITS[4][1] - np.radians(0.5)
    T_edge = kin.nominal_tip(q)
    q[4] = 0.2
    T_inside = kin.nominal_tip(q)
    dq = np.zeros(6)
    dq[4] = -np.radians(1.0)  # q_true = reading + dq: the reading must be 1 deg larger
    arm = CorrectedArm(world.arms["psm1"], ArmCorrection("psm1", dq, kin.T_world_rcm), kin)
    assert kin.reachable(T_edge) and kin.reachable(T_inside)
    assert arm.reachable(T_inside) and not arm.reachable(T_edge)
    arm.command_for(T_inside)  # no error: the check and the command agree
    with pytest.raises(IKError):
        arm.command_for(T_edge)


def test_a_joint_whose_play_take_up_would_pass_its_limit_stops_at_the_limit():
    """The end of the wrist pitch 0.01 deg inside its limit, approached from below with
    0.2 deg of play: the compensated reading (end + play) would pass the limit, so the command
    stops at the limit instead of refusing the pose (seen refusing a path point 0.0002 rad
    past a limit on every retry); a pose whose end itself is past the limit is still refused."""
    from autosurg.sim.kinematics import JOINT_LIMITS
    from autosurg.world import parse_scenario

    world = SimWorld(parse_scenario("rings:\n  red: hidden\n", default_name="empty"), seed=0, realism="ideal")
    kin = psm_kinematics(world.layout.T_world_rcm)["psm1"]
    q = np.array([0.1, 0.05, 0.13, 0.2, 0.0, 0.1])
    hi = JOINT_LIMITS[4][1]
    play = np.zeros(6)
    play[4] = np.radians(0.2)
    arm = CorrectedArm(world.arms["psm1"], ArmCorrection("psm1", np.zeros(6), kin.T_world_rcm, play), kin)
    q[4] = 0.2
    arm.command_for(kin.nominal_tip(q))  # from below: the play is taken up upwards next
    q[4] = hi - np.radians(0.01)
    cmd = arm.command_for(kin.nominal_tip(q))
    assert cmd[4] == pytest.approx(hi) and np.all(cmd <= JOINT_LIMITS[:, 1] + 1e-12)
    q[4] = hi + np.radians(0.3)
    with pytest.raises(IKError):
        arm.command_for(kin.nominal_tip(q))

"""Arm errors of the error model: what the robot believes against where its tool truly is."""

from __future__ import annotations

import numpy as np
import pytest

from autosurg.sim import SimWorld
from autosurg.sim.kinematics import jacobian
from autosurg.sim.layout import tool_down_pose
from autosurg.sim.realism import DVRK, HARSH
from autosurg.world import Pose, parse_scenario

#: No ring in play, so that nothing but the pegs is in the tool's way.
EMPTY = parse_scenario("rings:\n  red: hidden\n", default_name="empty")


def _workspace_samples(world, arm, rng, n):
    """Random reachable tool-down poses of the task workspace (x 10-90 mm from the centre line
    on the arm's side, |y| <= 50 mm, tip 1.5-40 mm above the board, any jaw heading), at least
    12 mm from every peg axis so that the tool moves freely."""
    side = -1.0 if world.layout.T_world_rcm[arm][0, 3] < 0 else 1.0
    kin = world.arms_state[arm].kin
    pegs = np.array(list(world.scenario.pegs.values()))
    out = []
    while len(out) < n:
        p = np.array([side * rng.uniform(0.01, 0.09), rng.uniform(-0.05, 0.05), rng.uniform(0.0015, 0.04)])
        if np.min(np.linalg.norm(pegs - p[:2], axis=1)) < 0.012:
            continue
        T = tool_down_pose(p, rng.uniform(-np.pi, np.pi))
        if kin.reachable(T):
            out.append(T)
    return out


def _averaged_error(world, arm, steps=20):
    """|true tip - believed tip| (m) with the belief averaged over ``steps`` readings."""
    believed, true = [], []
    for _ in range(steps):
        world.step(control_steps=1)
        believed.append(world.arms[arm].measured_pose().position)
        true.append(world.tool_tip(arm)[:3, 3])
    return float(np.linalg.norm(np.mean(true, axis=0) - np.mean(believed, axis=0)))


@pytest.mark.parametrize("profile, seed", [(DVRK, 0), (DVRK, 5), (HARSH, 1), (HARSH, 6)])
def test_tip_error_over_the_workspace_lies_in_the_profile_range(profile, seed):
    world = SimWorld(EMPTY, realism=profile, seed=seed)
    lo, hi = profile.kinematics.tip_error_mm
    rng = np.random.default_rng(100 + seed)
    errors = []
    for arm in ("psm1", "psm2"):
        for T in _workspace_samples(world, arm, rng, 8):
            world.arms[arm].servo_pose(Pose.from_matrix(T))
            world.step(0.35)
            errors.append(_averaged_error(world, arm) * 1e3)
    errors = np.array(errors)
    # averaged readings leave ~0.02 mm of noise (harsh); the backlash is inside the range by construction
    assert errors.min() >= lo - 0.05 and errors.max() <= hi + 0.05, errors.round(2)
    assert errors.max() - errors.min() > 0.05  # the error varies over the workspace


def test_ideal_readings_are_the_truth():
    world = SimWorld(EMPTY, seed=2)
    arm = world.arms["psm1"]
    for T in _workspace_samples(world, "psm1", np.random.default_rng(0), 3):
        arm.servo_pose(Pose.from_matrix(T))
        world.step(0.2)
        np.testing.assert_allclose(arm.measured_pose().as_matrix(), world.tool_tip("psm1"), atol=1e-9)
        np.testing.assert_array_equal(arm.measured_joints(), world.true_joints("psm1"))


def test_dvrk_servo_lands_off_the_commanded_pose_by_the_hidden_error():
    world = SimWorld(EMPTY, realism=DVRK, seed=3)
    arm = world.arms["psm2"]
    T = tool_down_pose(np.array([0.05, 0.02, 0.02]), np.pi / 2)
    arm.servo_pose(Pose.from_matrix(T))
    world.step(0.5)
    belief = np.mean([arm.measured_pose().position for _ in range(1)], axis=0)
    assert np.linalg.norm(belief - T[:3, 3]) < 1e-4  # the robot thinks it is there
    off = np.linalg.norm(world.tool_tip("psm2")[:3, 3] - T[:3, 3]) * 1e3
    assert 1.0 - 0.1 <= off <= 3.0 + 0.1  # it is not (plus the reading noise)


def test_readings_are_noisy_per_control_step_and_agree_within_one():
    world = SimWorld(EMPTY, realism=DVRK, seed=4)
    world.step(0.3)
    reads, jaws = [], []
    for _ in range(300):
        world.step(control_steps=1)
        a = world.arms["psm1"].measured_joints()
        np.testing.assert_array_equal(a, world.arms["psm1"].measured_joints())  # same step, same reading
        reads.append(a)
        jaws.append(world.arms["psm1"].jaw_angle())
    sigma = np.std(np.array(reads), axis=0)
    expected = np.radians(DVRK.kinematics.encoder_noise_deg)
    assert 0.8 * expected < sigma[0] < 1.2 * expected
    assert 0.8e-5 < sigma[2] < 1.2e-5  # insertion, 0.01 mm
    assert 0.8 < np.degrees(np.std(jaws)) / DVRK.kinematics.jaw_noise_deg < 1.2


def test_backlash_makes_the_true_joint_depend_on_the_direction_of_approach():
    world = SimWorld(EMPTY, realism=HARSH, seed=5)
    arm = world.arms["psm1"]
    q = arm.measured_joints().copy()
    delta = np.zeros(6)
    delta[0] = np.radians(2.0)
    true, tips = [], []
    for sign in (1.0, -1.0):
        arm.servo_joints(q + sign * delta)
        world.step(0.4)
        arm.servo_joints(q)
        world.step(0.6)
        true.append(world.true_joints("psm1"))
        tips.append(world.tool_tip("psm1")[:3, 3])
        np.testing.assert_allclose(
            arm.measured_joints()[0], q[0], atol=5 * np.radians(HARSH.kinematics.encoder_noise_deg)
        )
    width = np.radians(HARSH.kinematics.backlash_outer_deg)
    # coming down from above the joint stops half the play high, from below half the play low
    assert true[0][0] - true[1][0] == pytest.approx(width, rel=0.05)
    lever = np.linalg.norm(jacobian(q)[:3, 0])
    assert np.linalg.norm(tips[0] - tips[1]) == pytest.approx(lever * width, rel=0.1)

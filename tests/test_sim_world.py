"""The simulated world: built-in scenarios are realisable and at rest, grasping holds and
releases, released rings end on the peg or on the board, the Arm protocol."""

import numpy as np
import pytest

from autosurg.interfaces import Arm
from autosurg.sim import SimWorld, realisability_problems, ring_grasp_pose
from autosurg.sim.layout import PEG_CLEARANCE, handover_poses
from autosurg.sim.world import JAW_CONTACT_ANGLE
from autosurg.world import Pose, builtin_names, load_scenario
from autosurg.world.scene import HANDOVER_POINT, PEG_HEIGHT, RING_TUBE_RADIUS

SCENARIOS = builtin_names()


@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_scenarios_reachable(name):
    assert realisability_problems(load_scenario(name)) == []


def test_handover_point_reachable_by_both_arms():
    from autosurg.sim.layout import SceneLayout

    layout = SceneLayout()
    for arm in ("psm1", "psm2"):
        for _label, T in handover_poses(arm):
            layout.kinematics(arm).inverse(T)
    assert np.allclose(handover_poses("psm1")[-1][1][:3, 3], HANDOVER_POINT)


@pytest.mark.parametrize("name", SCENARIOS)
def test_builtin_scenarios_at_rest(name):
    world = SimWorld(load_scenario(name))
    start = {c: world.ring_transform(c)[:3, 3].copy() for c in world.scenario.rings}
    pegs = {c: world.ring_peg(c) for c in start}
    world.step(0.4)
    for c, p0 in start.items():
        assert np.linalg.norm(world.ring_transform(c)[:3, 3] - p0) < 5e-4, c
        assert world.ring_at_rest(c), c
        assert world.ring_peg(c) == pegs[c]
        ring = world.scenario.rings[c]
        assert world.ring_peg(c) == ring.peg
        if ring.hand:
            assert world.ring_holders(c) == (ring.hand,)


def _grasp(world, arm, colour, angle):
    a = world.arms[arm]
    T = world.ring_transform(colour)
    G = ring_grasp_pose(T[:3, 3], angle)
    above = G.copy()
    above[2, 3] += 0.02
    a.open_jaw()
    a.servo_pose(Pose.from_matrix(above))
    world.step(0.6)
    a.servo_pose(Pose.from_matrix(G))
    world.step(0.4)
    a.close_jaw()
    world.step(0.4)
    return G


def _carry(world, arm, T):
    world.arms[arm].servo_pose(Pose.from_matrix(T))
    world.step(1.0)


def test_ring_released_above_its_peg_ends_on_the_peg():
    world = SimWorld(load_scenario("c"))  # red ring at (-0.045, 0.012) on psm1's half
    arm = world.arms["psm1"]
    assert isinstance(arm, Arm)
    G = _grasp(world, "psm1", "red", np.pi)
    assert world.ring_holders("red") == ("psm1",)
    assert abs(arm.jaw_angle() - JAW_CONTACT_ANGLE) < 0.03  # jaws stopped on the tube
    lift = G.copy()
    lift[2, 3] = PEG_HEIGHT + PEG_CLEARANCE + RING_TUBE_RADIUS
    _carry(world, "psm1", lift)
    assert world.ring_transform("red")[2, 3] > PEG_HEIGHT
    peg = np.array([*world.scenario.pegs["red"], PEG_HEIGHT + PEG_CLEARANCE])
    _carry(world, "psm1", ring_grasp_pose(peg, np.pi))
    np.testing.assert_allclose(world.ring_transform("red")[:2, 3], peg[:2], atol=1e-3)
    arm.open_jaw()
    world.step(1.2)
    assert world.ring_holders("red") == ()
    assert world.ring_peg("red") == "red"
    assert world.ring_transform("red")[2, 3] < 0.004  # slid all the way down
    assert world.ring_at_rest("red")
    assert ("red", "red") in world.ground_truth_facts().on


def test_ring_released_above_the_board_ends_on_the_board():
    world = SimWorld(load_scenario("c"))
    G = _grasp(world, "psm2", "green", 0.0)
    drop = G.copy()
    drop[:3, 3] = [0.03, 0.0, 0.03]  # clear of pegs
    _carry(world, "psm2", drop)
    world.arms["psm2"].open_jaw()
    world.step(1.0)
    assert world.ring_on_board("green") and world.ring_at_rest("green")
    assert world.ring_peg("green") is None
    # a jaw closing far from any ring holds nothing and closes fully
    world.arms["psm2"].close_jaw()
    world.step(0.3)
    assert world.ring_holders("green") == () and world.arms["psm2"].jaw_angle() < 0.05
    assert "psm2" in world.ground_truth_facts().closed_grippers


def test_servo_out_of_reach_is_refused_and_arm_keeps_its_goal():
    world = SimWorld(load_scenario("a"))
    arm = world.arms["psm1"]
    goal = arm.goal_pose().position.copy()
    from autosurg.sim import IKError

    with pytest.raises(IKError, match="psm1"):
        arm.servo_pose(Pose(np.array([0.3, 0.0, 0.0])))
    np.testing.assert_allclose(arm.goal_pose().position, goal)


def test_ground_truth_facts_of_scenario_b():
    world = SimWorld(load_scenario("b"))
    facts = world.ground_truth_facts()
    assert sorted(facts.on) == [("blue", "red"), ("green", "green"), ("red", "blue")]
    assert ("psm1", "red") in facts.reachable_rings and ("psm2", "red") not in facts.reachable_rings
    assert ("psm2", "green") in facts.reachable_rings
    assert facts.closed_grippers == frozenset() and facts.in_hand == ()


def test_the_drawn_clevis_joins_the_wrist_pitch_and_yaw_axes_in_any_pose():
    # without it the jaws float apart from the shaft's end in every image
    import mujoco

    from autosurg.sim.model import CLEVIS_RADIUS

    world = SimWorld(load_scenario("a"), seed=0)
    m, d = world.model, world.data
    rng = np.random.default_rng(3)
    for arm in ("psm1", "psm2"):
        link5, link6 = m.body(f"{arm}_link5").id, m.body(f"{arm}_link6").id
        clevis = [
            g
            for g in range(m.ngeom)
            if m.geom_bodyid[g] == link5
            and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
            and abs(m.geom_size[g][0] - CLEVIS_RADIUS) < 1e-9
        ]
        assert len(clevis) == 1
        g = clevis[0]
        for _ in range(3):
            for j in ("j5", "j6"):
                d.qpos[m.jnt_qposadr[m.joint(f"{arm}_{j}").id]] = rng.uniform(-1.0, 1.0)
            mujoco.mj_kinematics(m, d)
            axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g][1]
            ends = [d.geom_xpos[g] - axis, d.geom_xpos[g] + axis]
            pitch_axis, yaw_axis = d.xpos[link5], d.xpos[link6]
            assert min(np.linalg.norm(e - pitch_axis) for e in ends) < 1e-6
            assert min(np.linalg.norm(e - yaw_axis) for e in ends) < 1e-6

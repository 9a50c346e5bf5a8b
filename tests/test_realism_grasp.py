"""The instrument as bodies: when a grasp holds, what the jaw reads, collisions, pushes by contact.

Profile ``ideal-contact``: the contact model without kinematic or camera errors, so that the
commanded grasp pose is exactly where the tool goes.
"""

from __future__ import annotations

import ast
import inspect
import math

import mujoco
import numpy as np
import pytest

from autosurg.sim import Fault, SimWorld, faults, ring_grasp_pose
from autosurg.sim.instrument import FRICTION_ANGLE, JAW_LENGTH, grasp_tolerances
from autosurg.world import Pose, load_scenario, parse_scenario
from autosurg.world.scene import RING_TUBE_RADIUS

ONE_RING = parse_scenario("rings:\n  red: {base: [-0.045, 0.012]}\n", default_name="one-ring")
r = RING_TUBE_RADIUS


def _approach_and_close(world, G, arm="psm1"):
    """Come down on ``G`` from 20 mm above with the jaw open and close; ``T`` 20 mm above."""
    a = world.arms[arm]
    above = G.copy()
    above[2, 3] += 0.02
    a.open_jaw()
    a.servo_pose(Pose.from_matrix(above))
    world.step(0.7)
    a.servo_pose(Pose.from_matrix(G))
    world.step(0.45)
    a.close_jaw()
    world.step(0.4)
    return above


def _grasp(world, G, arm="psm1", ring="red"):
    """Approach ``G`` from 20 mm above, close, lift 20 mm: (the ring's rise (m), the jaw angle
    after closing (rad))."""
    z0 = world.ring_transform(ring)[2, 3]
    above = _approach_and_close(world, G, arm)
    jaw = world.arms[arm].jaw_angle()
    world.arms[arm].servo_pose(Pose.from_matrix(above))
    world.step(0.5)
    return world.ring_transform(ring)[2, 3] - z0, jaw


def _pose(world, yaw=0.0, up=0.0, lateral=0.0):
    """The red ring's grasp pose at angle pi, turned ``yaw`` about the approach, moved ``up``
    (m, the tube's centre then lies beyond the jaw ends) and ``lateral`` (m, closing direction)."""
    T = world.ring_transform("red")
    G = ring_grasp_pose(T[:3, 3], np.pi)
    c, s = math.cos(yaw), math.sin(yaw)
    G[:3, :3] = G[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    G[:3, 3] += np.array([0, 0, up]) + lateral * G[:3, 1]
    return G


def test_derived_tolerances():
    tol = grasp_tolerances()
    assert math.degrees(tol["yaw_rad"]) == pytest.approx(math.degrees(math.atan(0.6)))
    assert tol["above_m"] == pytest.approx(r * 0.6 / math.sqrt(1 + 0.36))
    assert tol["below_m"] == r
    half = math.radians(20.0)
    assert tol["lateral_m"] == pytest.approx(
        JAW_LENGTH * math.sin(half) - math.sqrt(r**2 - (JAW_LENGTH * (1 - math.cos(half))) ** 2)
    )


@pytest.mark.parametrize(
    "yaw_deg, up_mm, lateral_mm, holds",
    [
        (0, 0.0, 0.0, True),  # hinge along the tube, tip on the core circle
        (20, 0.0, 0.0, True),  # turned within the friction cone (31 deg)
        (45, 0.0, 0.0, True),  # beyond it, but the free ring turns into the closing jaws
        (60, 0.0, 0.0, False),  # too far for that
        (90, 0.0, 0.0, False),  # the tube along the closing direction
        (0, 0.4, 0.0, True),  # 0.4 mm high: below r sin(atan mu) = 0.77 mm
        (0, 1.2, 0.0, False),  # 1.2 mm high: the jaw ends close over the tube's top
        (0, -1.0, 0.0, True),  # 1 mm deeper: the tube further up the jaws
        (0, 0.0, 1.5, True),  # 1.5 mm sideways: within 2.1 mm, the first jaw slides the ring over
        (0, 0.0, 3.0, False),  # 3 mm sideways: an open jaw lands on the tube
    ],
)
def test_a_grasp_holds_only_within_the_geometric_tolerance(yaw_deg, up_mm, lateral_mm, holds):
    world = SimWorld(ONE_RING, realism="ideal-contact")
    rise, _ = _grasp(world, _pose(world, math.radians(yaw_deg), up_mm * 1e-3, lateral_mm * 1e-3))
    assert (world.ring_holders("red") == ("psm1",)) is holds
    assert bool(rise > 0.015) is holds  # a held ring goes up with the tool


@pytest.mark.parametrize("up_mm", [0.0, -1.0])
def test_the_jaw_angle_on_a_ring_comes_from_the_contact(up_mm):
    world = SimWorld(ONE_RING, realism="ideal-contact")
    _, jaw = _grasp(world, _pose(world, up=up_mm * 1e-3))
    depth = JAW_LENGTH + up_mm * 1e-3  # hinge to the tube's centre
    assert math.degrees(jaw) == pytest.approx(math.degrees(2 * math.asin(r / depth)), abs=1.0)


@pytest.mark.parametrize("yaw_deg, holds", [(0, True), (20, True), (40, False), (90, False)])
def test_a_ring_held_by_the_other_arm_is_pinched_only_within_the_friction_cone(yaw_deg, holds):
    from autosurg.world.scene import HANDOVER_POINT

    world = SimWorld(parse_scenario("rings:\n  red: {hand: psm1}\n", default_name="held"), realism="ideal-contact")
    world.arms["psm1"].servo_pose(Pose.from_matrix(ring_grasp_pose(np.array(HANDOVER_POINT), np.pi)))
    world.step(1.0)
    T = world.ring_transform("red")
    G = ring_grasp_pose(T[:3, 3], 0.0, T[:3, 2])  # the opposite point; held, the ring cannot turn into the jaws
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    G[:3, :3] = G[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    _approach_and_close(world, G, "psm2")
    assert ("psm2" in world.ring_holders("red")) is holds


def test_ghost_grasp_holds_in_any_orientation():
    world = SimWorld(ONE_RING)  # ideal: the instrument of before
    _grasp(world, _pose(world, math.radians(90)))
    assert world.ring_holders("red") == ("psm1",)


def test_grasp_of_a_ring_on_a_peg_clears_the_peg():
    world = SimWorld(load_scenario("a"), realism="ideal-contact")  # red ring on the grey1 peg
    peg = world.model.geom("peg_grey1").id
    T = world.ring_transform("red")
    G = ring_grasp_pose(T[:3, 3], np.pi)
    touched = []
    a = world.arms["psm1"]
    above = G.copy()
    above[2, 3] += 0.02
    a.open_jaw()
    a.servo_pose(Pose.from_matrix(above))
    world.step(0.6)
    a.servo_pose(Pose.from_matrix(G))
    for _ in range(80):  # coming down beside the peg, the tool must not touch it
        world.step(control_steps=1)
        touched += [
            i
            for i in range(world.data.ncon)
            if peg in world.data.contact.geom[i]
            and mujoco.mj_id2name(
                world.model, mujoco.mjtObj.mjOBJ_GEOM, int(sum(world.data.contact.geom[i]) - peg)
            ).startswith("psm")
        ]
    a.close_jaw()
    world.step(0.4)
    assert world.ring_holders("red") == ("psm1",) and not touched


def _tool_peg_gap(world, arm, peg_geom):
    """Smallest signed distance (m) between the arm's colliding tool geoms and a peg."""
    names = [f"{arm}_jaw_a", f"{arm}_jaw_b", f"{arm}_wrist", f"{arm}_shaft"]
    return min(
        mujoco.mj_geomDistance(world.model, world.data, world.model.geom(n).id, peg_geom, 0.05, None) for n in names
    )


@pytest.mark.parametrize("profile, blocked", [("ideal-contact", True), ("ideal", False)])
def test_a_peg_stops_the_tool(profile, blocked):
    world = SimWorld(ONE_RING, realism=profile)
    a = world.arms["psm1"]
    px, py = world.scenario.pegs["grey2"]  # (-0.03, -0.045)
    peg = world.model.geom("peg_grey2").id
    start = np.eye(4)
    start[:3, :3] = world.home_pose("psm1")[:3, :3]
    start[:3, 3] = [px - 0.015, py, 0.012]
    a.servo_pose(Pose.from_matrix(start))
    world.step(1.0)
    gap, off_line = np.inf, 0.0
    for k in range(300):  # a straight line through the peg's axis at 40 mm/s, then holding the goal
        goal = start.copy()
        goal[0, 3] = px - 0.015 + 0.03 * min(k / 300 * 1.5, 1.0)
        a.servo_pose(Pose.from_matrix(goal))
        world.step(control_steps=1)
        gap = min(gap, _tool_peg_gap(world, "psm1", peg))
        tip = world.tool_tip("psm1")[:3, 3]
        off_line = max(off_line, float(np.hypot(tip[1] - py, tip[2] - 0.012)))
    if blocked:
        # the peg stops the jaws: contact without interpenetration beyond the contacts'
        # softness; the position-servoed arm gives way and slides round the peg
        assert gap > -5e-4 and off_line > 1e-3
    else:
        assert gap < -2e-4 and off_line < 1e-4  # the ghost passes through, on its line


def test_a_push_happens_by_contact():
    world = SimWorld(
        ONE_RING, realism="ideal-contact", faults=[Fault("push", at_time=0.05, ring="red", distance=0.015)], seed=3
    )
    pusher = world.model.geom("pusher").id
    ring_geoms = set(world.ring_geom_ids("red"))
    start = world.ring_transform("red")[:3, 3].copy()
    prev, jumps, touching = start.copy(), [], 0
    for _ in range(200):
        world.step(control_steps=1)
        now = world.ring_transform("red")[:3, 3].copy()
        jumps.append(np.linalg.norm(now - prev))
        prev = now
        g = world.data.contact.geom[: world.data.ncon]
        touching += any((pusher in pair) and (set(pair) & ring_geoms) for pair in map(tuple, g))
    moved = np.linalg.norm(prev[:2] - start[:2])
    assert moved == pytest.approx(0.015, abs=0.002)
    assert touching > 20  # the rod touched the ring for the whole push
    assert max(jumps) < 1e-3  # it slid: no step of more than 1 mm in 5 ms (a teleport would be 15 mm)
    assert world.ring_on_board("red") and world.ring_at_rest("red")


def test_slip_and_missed_grasp_with_jaw_bodies():
    held = parse_scenario("rings:\n  red: {hand: psm1}\n  blue: {base: [0.045, -0.02]}\n", default_name="held")
    world = SimWorld(held, realism="ideal-contact", faults=[Fault("slip", at_time=0.1, ring="red")])
    assert world.ring_holders("red") == ("psm1",)
    world.step(0.7)
    assert world.ring_holders("red") == () and world.ring_transform("red")[2, 3] < 0.01
    assert world.arms["psm1"].jaw_angle() < 0.05  # the jaws passed through the tube and closed
    world = SimWorld(held, realism="ideal-contact", faults=[Fault("grasp_miss", on_event="grasp", arm="psm2")])
    T = world.ring_transform("blue")
    rise, jaw = _grasp(world, ring_grasp_pose(T[:3, 3], 0.0), arm="psm2", ring="blue")
    assert world.ring_holders("blue") == () and rise < 0.003 and jaw < 0.05
    assert any(r.kind == "grasp_miss" and r.fired for r in world.faults.log)


def test_the_fault_injector_uses_only_public_world_methods():
    tree = ast.parse(inspect.getsource(faults))
    private = sorted(
        {
            n.attr
            for n in ast.walk(tree)
            if isinstance(n, ast.Attribute)
            and isinstance(n.value, ast.Name)
            and n.value.id == "world"
            and n.attr.startswith("_")
        }
    )
    assert private == []


def test_friction_angle_is_the_models_friction():
    world = SimWorld(ONE_RING, realism="ideal-contact")
    m = world.model
    pair = m.pair("psm1_jaw_a_red_0").id
    assert m.pair_friction[pair][0] == pytest.approx(math.tan(FRICTION_ANGLE))

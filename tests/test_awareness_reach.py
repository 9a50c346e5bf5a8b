"""Situation awareness against the simulator's kinematics and geometry: reachability from the
arms' inverse kinematics at the actual targets, a held ring kept on its peg until extracted,
pegs perception did not find, and the scenario-file rule of ``autosurg plan``.

Expectations are independent of the code under test: poses built by the simulator's own
helpers (``sim.layout.ring_grasp_pose``) and solved by its IK with the solution checked by
forward kinematics, ring surfaces sampled point by point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autosurg.awareness import ArmReading, RingSighting, Situation, facts_from_scenario, grasp_transform, peg_target
from autosurg.awareness.geometry import JAW_CONTACT_ANGLE, ring_frame
from autosurg.awareness.targets import PLACE_CLEARANCE, extraction_target
from autosurg.reasoning import TaskPlanner
from autosurg.sim import IKError, SceneLayout
from autosurg.sim.layout import ring_grasp_pose, tool_down_pose, translation
from autosurg.world import builtin_names, load_scenario
from autosurg.world.scene import (
    CENTRE_LINE_MARGIN,
    DEFAULT_HOMES,
    DEFAULT_PEGS,
    PEG_HEIGHT,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)

SIDES = {"psm1": "left", "psm2": "right"}
#: PSM2 moved so that its IK reaches part of its half only (tests/test_execution_outcomes.py
#: runs an episode with it).
NARROW = SceneLayout(T_world_rcm={"psm1": translation([-0.09, 0.0, 0.11]), "psm2": translation([0.10, -0.07, 0.10])})


def ik_reaches(kin, T: np.ndarray) -> bool:
    """The simulator's IK finds joints whose forward kinematics give ``T``."""
    try:
        q = kin.inverse(T)
    except IKError:
        return False
    F = kin.forward(q)
    assert np.linalg.norm(F[:3, 3] - T[:3, 3]) < 1e-4 and np.allclose(F[:3, :3], T[:3, :3], atol=1e-3)
    return True


def side_serves(arm: str, x: float) -> bool:
    return abs(x) <= CENTRE_LINE_MARGIN or (x < 0) == (SIDES[arm] == "left")


def situation(layout: SceneLayout, rings: dict, pegs=DEFAULT_PEGS, expected=()) -> Situation:
    kin = {a: layout.kinematics(a) for a in SIDES}
    sa = Situation(pegs, SIDES, reach={a: kin[a].reachable for a in SIDES}, expected_pegs=expected)
    for a in SIDES:
        sa.update_arm(ArmReading(a, tool_down_pose(np.array(DEFAULT_HOMES[a])), math.radians(60), False), 0.0)
    sa.update_rings(
        {
            c: RingSighting(c, np.array([x, y, RING_TUBE_RADIUS]), np.array([0.0, 0.0, 1.0]))
            for c, (x, y) in rings.items()
        },
        0.0,
    )
    return sa


def test_peg_reachability_comes_from_the_arms_kinematics():
    f = situation(NARROW, {}).facts()
    kin = {a: NARROW.kinematics(a) for a in SIDES}
    expected = set()
    for arm in SIDES:
        for peg, (x, y) in DEFAULT_PEGS.items():
            hold = np.array([x, y, PEG_HEIGHT + PLACE_CLEARANCE])
            if side_serves(arm, x) and any(
                ik_reaches(kin[arm], ring_grasp_pose(hold, 2 * math.pi * k / 8)) for k in range(8)
            ):
                expected.add((arm, peg))
    assert f.reachable_pegs == expected
    # the kinematics decided something the side of the board alone would not have
    assert ("psm2", "green") not in expected and ("psm2", "yellow") in expected


def spots_on_the_board(rng: np.random.Generator, n: int) -> list[tuple[float, float]]:
    """Ring centres on PSM2's half, clear of the pegs (a ring on a peg also needs its lift)."""
    out: list[tuple[float, float]] = []
    while len(out) < n:
        xy = (float(rng.uniform(0.01, 0.09)), float(rng.uniform(-0.06, 0.06)))
        if all(math.dist(xy, p) > 0.012 for p in DEFAULT_PEGS.values()):
            out.append(xy)
    return out


def test_ring_reachability_comes_from_the_arms_kinematics():
    rng = np.random.default_rng(4)
    kin = NARROW.kinematics("psm2")
    seen = set()
    corner = [(0.085, 0.055), (0.075, 0.06), (0.06, 0.06)]  # the far corner, out of PSM2's reach here
    for k in range(6):
        spots = dict(zip(("red", "green", "blue", "yellow"), spots_on_the_board(rng, 4), strict=True))
        if k < len(corner):
            spots["red"] = corner[k]
        f = situation(NARROW, spots).facts()
        for c, (x, y) in spots.items():
            c3 = np.array([x, y, RING_TUBE_RADIUS])
            expect = any(ik_reaches(kin, ring_grasp_pose(c3, 2 * math.pi * k / 8)) for k in range(8))
            assert (("psm2", c) in f.reachable_rings) == expect, (c, x, y)
            assert ("psm1", c) not in f.reachable_rings  # not its region
            seen.add(expect)
    assert seen == {True, False}


def test_a_ring_on_a_peg_needs_its_extraction_lift_reachable_too():
    # a reach check that refuses anything above 20 mm: the grasp at the board is fine, the
    # lift out of the peg is not
    low = {a: (lambda T: T[2, 3] < 0.02) for a in SIDES}
    sa = Situation(DEFAULT_PEGS, SIDES, reach=low)
    sa.update_rings(
        {
            "red": RingSighting("red", np.array([*DEFAULT_PEGS["grey1"], RING_TUBE_RADIUS]), np.array([0, 0, 1.0])),
            "blue": RingSighting("blue", np.array([-0.045, -0.02, RING_TUBE_RADIUS]), np.array([0, 0, 1.0])),
        },
        0.0,
    )
    assert sa.ring_reachable("psm1", "blue") and not sa.ring_reachable("psm1", "red")
    T_ring = sa.ring_transform("red")
    G = grasp_transform(T_ring[:3, 3], T_ring[:3, 2], 0.0)
    assert low["psm1"](G) and not low["psm1"](extraction_target(G, np.linalg.inv(G) @ T_ring))


@pytest.mark.parametrize("name", builtin_names())
def test_the_scenario_file_rule_agrees_with_the_kinematics_on_the_builtins(name):
    # `autosurg plan` reasons from the scenario's geometry without a robot; with the
    # simulator's layout its reachability is what IK gives
    sc = load_scenario(name)
    rings = {c: sc.ring_position(c) for c in sc.rings if sc.ring_position(c) is not None}
    f = situation(SceneLayout(), rings, pegs=sc.pegs).facts()
    g = facts_from_scenario(sc)
    assert (f.reachable_rings, f.reachable_pegs, set(f.on)) == (g.reachable_rings, g.reachable_pegs, set(g.on))


def torus_min_z(T_ring: np.ndarray, n: int = 180) -> float:
    """Lowest point of a ring's surface, sampled (u around the ring, v around the tube)."""
    u, v = np.meshgrid(
        np.linspace(0, 2 * math.pi, n, endpoint=False), np.linspace(0, 2 * math.pi, n // 3, endpoint=False)
    )
    rho = RING_MAJOR_RADIUS + RING_TUBE_RADIUS * np.cos(v)
    local = np.stack([rho * np.cos(u), rho * np.sin(u), RING_TUBE_RADIUS * np.sin(v)], axis=-1).reshape(-1, 3)
    return float((local @ T_ring[:3, :3].T + T_ring[:3, 3])[:, 2].min())


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0])
def test_a_held_ring_stays_on_its_peg_until_lifted_off(tilt_deg):
    peg = DEFAULT_PEGS["grey1"]
    n = np.array([math.sin(math.radians(tilt_deg)), 0.0, math.cos(math.radians(tilt_deg))])
    base = ring_frame(np.array([peg[0] + 0.001, peg[1], RING_TUBE_RADIUS + RING_MAJOR_RADIUS * n[0]]), n)
    sa = Situation(DEFAULT_PEGS, SIDES)
    G = grasp_transform(base[:3, 3], base[:3, 2], 0.5)
    sa.update_arm(ArmReading("psm2", tool_down_pose(np.array(DEFAULT_HOMES["psm2"])), math.radians(60), False), 0.0)
    sa.update_arm(ArmReading("psm1", G, JAW_CONTACT_ANGLE, True), 0.0)
    sa.update_rings({"red": RingSighting("red", base[:3, 3], base[:3, 2])}, 0.0)
    assert sa.mark_grasp("psm1", "red")
    checked = {True: 0, False: 0}
    for lift in np.arange(0.0, 0.034, 0.0005):
        T_tip = G.copy()
        T_tip[2, 3] += lift
        sa.update_arm(ArmReading("psm1", T_tip, JAW_CONTACT_ANGLE, True), 0.1)
        low = torus_min_z(sa.ring_transform("red"))
        if abs(low - PEG_HEIGHT) < 2e-4:
            continue  # within the sampling error of the surface
        f = sa.facts()
        assert f.in_hand == (("psm1", "red"),)
        assert (("red", "grey1") in f.on) == (low < PEG_HEIGHT), lift
        checked[low < PEG_HEIGHT] += 1
    assert checked[True] > 10 and checked[False] > 5


def test_a_replan_between_grasp_and_extraction_still_extracts():
    peg = DEFAULT_PEGS["grey1"]
    c = np.array([peg[0], peg[1], RING_TUBE_RADIUS])
    G = grasp_transform(c, np.array([0.0, 0.0, 1.0]), 0.5)
    sa = situation(SceneLayout(), {"red": peg})
    sa.update_arm(ArmReading("psm1", G, JAW_CONTACT_ANGLE, True), 0.1)
    assert sa.mark_grasp("psm1", "red")
    f = sa.facts()
    assert ("red", "grey1") in f.on and ("psm1", "red") in f.in_hand
    plan = TaskPlanner(timeout=10).plan(f, "sequential", False, 10)
    assert [a.atom for a in plan.actions] == ["extract(psm1,ring,red)", "move(psm1,peg,red)", "release(psm1)"]


def test_pegs_perception_did_not_find_are_named_and_left_out_of_the_facts():
    seen = {p: xy for p, xy in DEFAULT_PEGS.items() if p not in ("blue", "grey3")}
    sa = situation(
        SceneLayout(), {"blue": (-0.045, -0.02), "red": DEFAULT_PEGS["grey3"]}, pegs=seen, expected=DEFAULT_PEGS
    )
    assert sa.pegs_not_seen == ["blue", "grey3"] and sa.describe()["pegs_not_seen"] == ["blue", "grey3"]
    atoms = sa.facts().to_atoms()
    assert not [a for a in atoms if "peg,blue" in a or "grey3" in a]
    assert "reachable(psm1,peg,red)" in atoms  # the pegs it found are there
    plan = TaskPlanner(timeout=10).plan(sa.facts(), "sequential", False, 10)
    assert plan.status == "unsatisfiable"  # the blue ring's peg is unavailable


def test_peg_target_turns_the_ring_when_its_heading_is_out_of_reach():
    T_tip = grasp_transform(np.array([-0.04, 0.0, 0.02]), np.array([0.0, 0.0, 1.0]), 0.0)
    T_ring = ring_frame(np.array([-0.04, 0.0, 0.02]), np.array([0.0, 0.0, 1.0]))
    T_tip_ring = np.linalg.inv(T_tip) @ T_ring
    peg = DEFAULT_PEGS["red"]
    free = peg_target(peg, T_tip, T_tip_ring)
    assert np.allclose(peg_target(peg, T_tip, T_tip_ring, reach=lambda T: True), free)

    def reach(T):  # only tool positions on the peg's -y side
        return T[1, 3] < peg[1] - 0.005

    assert not reach(free)
    T = peg_target(peg, T_tip, T_tip_ring, reach=reach)
    assert reach(T)
    ring = T @ T_tip_ring
    assert np.allclose(ring[:2, 3], peg, atol=1e-12) and ring[2, 3] == pytest.approx(PEG_HEIGHT + PLACE_CLEARANCE)
    assert ring[:3, 2] == pytest.approx([0, 0, 1], abs=1e-12)
    assert np.allclose(peg_target(peg, T_tip, T_tip_ring, reach=lambda T: False), free)  # none reachable: unchanged

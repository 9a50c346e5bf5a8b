"""Situation awareness without the simulator: geometry, targets, facts, failure checks.

Expectations are independent: brute-force searches, sampled distances, analytic poses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autosurg.awareness import (
    ArmReading,
    RingSighting,
    Situation,
    check_carry,
    check_grasp,
    check_move_peg,
    check_move_ring,
    core_circle_distance,
    grasp_candidates,
    grasp_transform,
    handover_targets,
    opposite_grasp,
    peg_target,
    ring_on_peg,
)
from autosurg.awareness.geometry import JAW_CONTACT_ANGLE, segment_distance
from autosurg.awareness.targets import extraction_target, peg_score
from autosurg.sim.layout import tool_down_pose
from autosurg.world import InconsistentFactsError
from autosurg.world.scene import (
    DEFAULT_PEGS,
    HANDOVER_POINT,
    PEG_HEIGHT,
    PEG_RADIUS,
    RING_MAJOR_RADIUS,
    RING_TUBE_RADIUS,
)

SIDES = {"psm1": "left", "psm2": "right"}


def tool_down(p, yaw=0.0):
    return tool_down_pose(np.asarray(p, float), yaw)


def sighting(colour, xy, z=RING_TUBE_RADIUS, t=0.0):
    return RingSighting(colour, np.array([xy[0], xy[1], z]), np.array([0.0, 0.0, 1.0]), np.zeros((0, 3)), t)


def situation(rings: dict, jaw=None, tips=None):
    sa = Situation(DEFAULT_PEGS, SIDES)
    tips = tips or {"psm1": tool_down([-0.05, 0, 0.05]), "psm2": tool_down([0.05, 0, 0.05])}
    for a in ("psm1", "psm2"):
        closed = (jaw or {}).get(a) is not None
        sa.update_arm(ArmReading(a, tips[a], (jaw or {}).get(a, math.radians(60)), closed), 0.0)
    sa.update_rings({c: sighting(c, xy) for c, xy in rings.items()}, 0.0)
    return sa


# ---------------------------------------------------------------------- geometry
def test_grasp_transform_pinches_the_tube_and_approaches_orthogonally():
    rng = np.random.default_rng(1)
    for _ in range(20):
        n = rng.normal(size=3)
        n[2] = abs(n[2]) + 0.5
        n /= np.linalg.norm(n)
        c = rng.uniform(-0.05, 0.05, 3)
        a = rng.uniform(-math.pi, math.pi)
        T = grasp_transform(c, n, a)
        assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12) and np.linalg.det(T[:3, :3]) > 0
        assert np.allclose(T[:3, 2], -n)  # approach along -normal
        assert core_circle_distance(T[:3, 3], c, n) < 1e-12  # tip on the core circle
        radial = T[:3, 3] - c
        assert abs(T[:3, 0] @ radial) < 1e-12  # hinge along the tangent
        assert np.allclose(T[:3, 1], radial / RING_MAJOR_RADIUS)


def test_segment_distance_matches_dense_sampling():
    rng = np.random.default_rng(2)
    u = np.linspace(0, 1, 401)
    for _ in range(30):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        P = p0 + u[:, None] * (p1 - p0)
        Q = q0 + u[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(P[:, None] - Q[None], axis=2))
        d = segment_distance(p0, p1, q0, q1)
        assert d <= brute + 1e-12 and brute - d < 5e-3


def test_ring_on_peg_tolerates_sensing_errors_on_both_sides():
    x, y = DEFAULT_PEGS["grey1"]
    threaded_max = RING_MAJOR_RADIUS - RING_TUBE_RADIUS - PEG_RADIUS  # the peg touches the hole's edge
    beside_min = RING_MAJOR_RADIUS + RING_TUBE_RADIUS + PEG_RADIUS  # the ring's outside touches the peg
    for d in (0.0, threaded_max, threaded_max + 0.003):  # threaded, seen up to 3 mm off
        assert ring_on_peg(np.array([x + d, y, RING_TUBE_RADIUS]), DEFAULT_PEGS) == "grey1"
    for d in (beside_min, beside_min - 0.003):  # beside the peg, seen up to 3 mm closer
        assert ring_on_peg(np.array([x, y - d, RING_TUBE_RADIUS]), DEFAULT_PEGS) is None
    assert ring_on_peg(np.array([x, y, PEG_HEIGHT + 0.005]), DEFAULT_PEGS) is None  # above the peg top


# ---------------------------------------------------------------------- targets
def test_grasp_point_maximises_the_distance_to_the_pegs():
    c, n = np.array([-0.05, -0.055, RING_TUBE_RADIUS]), np.array([0.0, 0.0, 1.0])
    best = grasp_candidates(c, n, DEFAULT_PEGS)[0]
    ang = np.linspace(-math.pi, math.pi, 3600, endpoint=False)
    pegs = np.array(list(DEFAULT_PEGS.values()))
    scores = [
        math.sqrt(
            sum(np.sum((c[:2] + RING_MAJOR_RADIUS * np.array([math.cos(a), math.sin(a)]) - p) ** 2) for p in pegs)
        )
        for a in ang
    ]
    a_star = ang[int(np.argmax(scores))]
    assert abs(math.remainder(best - a_star, 2 * math.pi)) < math.radians(5.1)


def test_grasp_point_from_observed_points_only_uses_seen_arcs():
    c, n = np.array([0.0, 0.0, RING_TUBE_RADIUS]), np.array([0.0, 0.0, 1.0])
    ang = np.linspace(0.2, 1.2, 40)  # only this arc is visible
    pts = c + np.column_stack([0.0085 * np.cos(ang), 0.0085 * np.sin(ang), np.full(40, 0.001)])
    best = grasp_candidates(c, n, DEFAULT_PEGS, pts)[0]
    assert 0.2 - 1e-9 <= best <= 1.2 + 1e-9
    core = c + RING_MAJOR_RADIUS * np.column_stack([np.cos(ang), np.sin(ang), np.zeros(40)])
    expect = ang[int(np.argmax(peg_score(core, np.array(list(DEFAULT_PEGS.values())))))]
    assert abs(best - expect) < 1e-9


def test_peg_target_puts_the_held_ring_above_the_peg_flat():
    T_tip = tool_down([-0.03, 0.01, 0.03], yaw=0.4)
    T_ring_tip = np.eye(4)
    T_ring_tip[:3, 3] = [0.0, -RING_MAJOR_RADIUS, 0.0]  # ring centre 7 mm along -y of the tool
    T_ring_tip[:3, :3] = np.diag([1.0, -1.0, -1.0])  # ring normal = -tool z
    goal = peg_target(DEFAULT_PEGS["red"], T_tip, T_ring_tip)
    ring = goal @ T_ring_tip
    assert np.allclose(ring[:2, 3], DEFAULT_PEGS["red"], atol=1e-12)
    assert ring[2, 3] == pytest.approx(PEG_HEIGHT + 0.006)
    assert ring[:3, 2] == pytest.approx([0, 0, 1], abs=1e-12)
    lifted = extraction_target(T_tip, T_ring_tip)
    assert (lifted @ T_ring_tip)[2, 3] == pytest.approx(PEG_HEIGHT + 0.008)
    assert np.allclose(lifted[:2, 3], T_tip[:2, 3]) and np.allclose(lifted[:3, :3], T_tip[:3, :3])


def test_handover_targets_centre_the_ring_and_grasp_opposite():
    rng = np.random.default_rng(3)
    for side in ("left", "right"):
        for _ in range(5):
            a = rng.uniform(-math.pi, math.pi)
            c = np.array([rng.uniform(-0.06, -0.03), rng.uniform(-0.03, 0.03), 0.02])
            T_tip = grasp_transform(c, np.array([0.0, 0.0, 1.0]), a)
            T_ring = np.eye(4)
            T_ring[:3, 3] = c
            T_tip_ring = np.linalg.inv(T_tip) @ T_ring
            T_main, T_free, T_target = handover_targets(side, T_tip, T_tip_ring)
            ring = T_main @ T_tip_ring
            assert np.allclose(ring[:3, 3], HANDOVER_POINT, atol=1e-12)
            assert ring[:3, 2] == pytest.approx([0, 0, 1], abs=1e-9)
            own = -1.0 if side == "left" else 1.0
            assert T_main[0, 3] == pytest.approx(own * RING_MAJOR_RADIUS, abs=1e-9)  # own side of the ring
            assert np.linalg.norm(T_main[:3, 3] - T_free[:3, 3]) == pytest.approx(2 * RING_MAJOR_RADIUS)
            assert np.allclose(opposite_grasp(ring, T_main)[:3, 3], T_free[:3, 3], atol=1e-9)


# ---------------------------------------------------------------------- facts
def test_facts_from_sightings_reach_by_side_on_pegs_and_distances():
    sa = situation({"red": DEFAULT_PEGS["grey1"], "yellow": (-0.05, -0.055), "green": (0.002, 0.03)})
    f = sa.facts()
    assert ("red", "grey1") in f.on and f.ring_on("yellow") is None
    assert ("psm1", "yellow") in f.reachable_rings and ("psm2", "yellow") not in f.reachable_rings
    assert {("psm1", "green"), ("psm2", "green")} <= f.reachable_rings  # within the centre-line margin
    assert ("psm2", "yellow") in f.reachable_pegs and ("psm1", "yellow") not in f.reachable_pegs
    d = math.dist((-0.05, 0, 0.05), (-0.05, -0.055, RING_TUBE_RADIUS))
    assert f.distance("psm1", "yellow") == round(d * 1000)
    assert not f.in_hand and not f.closed_grippers


def test_hold_follows_the_jaw_and_the_ring():
    c = np.array([-0.05, -0.02, RING_TUBE_RADIUS])
    T_tip = grasp_transform(c, np.array([0.0, 0.0, 1.0]), 0.3)
    sa = situation({"blue": c[:2]}, tips={"psm1": T_tip, "psm2": tool_down([0.05, 0, 0.05])})
    sa.update_arm(ArmReading("psm1", T_tip, 0.0, True), 0.1)  # closed on nothing
    assert not sa.mark_grasp("psm1", "blue")
    assert check_grasp(sa, "grasp(psm1,ring,blue)", "psm1", "blue", False).kind == "grasp_failed"
    sa.update_arm(ArmReading("psm1", T_tip, JAW_CONTACT_ANGLE, True), 0.2)  # stopped on the tube
    assert sa.mark_grasp("psm1", "blue")
    f = sa.facts()
    assert f.in_hand == (("psm1", "blue"),) and f.closed_grippers == frozenset({"psm1"})
    # carried: the prediction moves with the tool
    T_up = T_tip.copy()
    T_up[2, 3] += 0.03
    sa.update_arm(ArmReading("psm1", T_up, JAW_CONTACT_ANGLE, True), 0.3)
    assert sa.ring_transform("blue")[2, 3] == pytest.approx(c[2] + 0.03)
    assert check_carry(sa, "move(psm1,center)", "psm1", "blue") is None
    # the ring is seen back on the board: it fell
    lost = sa.update_rings({"blue": sighting("blue", c[:2], t=0.4)}, 0.4)
    assert lost == ["blue"] and sa.holder("blue") is None
    assert check_carry(sa, "move(psm1,center)", "psm1", "blue").kind == "ring_fallen"
    assert sa.facts().closed_grippers == frozenset({"psm1"}) and not sa.facts().in_hand


def test_failure_checks_for_moves():
    sa = situation({"red": (-0.045, 0.012), "blue": DEFAULT_PEGS["red"]})
    assert check_move_ring(sa, "move(psm1,ring,red)", "psm1", "red") is None
    assert check_move_ring(sa, "move(psm2,ring,red)", "psm2", "red").kind == "ring_unreachable"
    assert check_move_ring(sa, "move(psm1,ring,blue)", "psm1", "blue").kind == "ring_moved"  # plan had it on the board
    sa.update_rings({"red": None}, 0.3)
    sa.update_rings({"red": None}, 1.0)
    assert check_move_ring(sa, "move(psm1,ring,red)", "psm1", "red").kind == "ring_not_retrieved"
    # placing on an occupied peg
    sa2 = situation({"red": (-0.045, 0.012), "blue": DEFAULT_PEGS["red"]})
    T = grasp_transform(np.array([-0.045, 0.012, RING_TUBE_RADIUS]), np.array([0.0, 0.0, 1.0]), 0.0)
    sa2.update_arm(ArmReading("psm1", T, JAW_CONTACT_ANGLE, True), 0.1)
    assert sa2.mark_grasp("psm1", "red")
    fail = check_move_peg(sa2, "move(psm1,peg,red)", "psm1", "red", "red")
    assert fail.kind == "peg_occupied" and "blue" in fail.message
    assert check_move_peg(sa2, "move(psm1,peg,grey1)", "psm1", "red", "grey1") is None


def test_a_ring_missed_before_the_frames_stop_stays_not_retrieved():
    # a frame misses the red ring, then no frame comes (dropped frames) while the arm goes on:
    # the ring counts as not retrieved on the arms' clock, not only from frame to frame
    # (it was once approached and grasped where last seen, after a push out of sight)
    sa = situation({"red": (-0.045, 0.012)})
    sa.update_rings({"red": None}, 0.3)
    for t in (0.5, 0.95):
        sa.update_arm(ArmReading("psm1", tool_down([-0.05, 0, 0.03]), math.radians(60), False), t)
    assert sa.unseen_for("red") == pytest.approx(0.65)
    fail = check_move_ring(sa, "move(psm1,ring,red)", "psm1", "red")
    assert fail is not None and fail.kind == "ring_not_retrieved"
    sa.update_rings({"red": sighting("red", (-0.04, 0.001), t=1.0)}, 1.0)  # seen again: retrieved
    assert sa.unseen_for("red") == 0.0 and check_move_ring(sa, "move(psm1,ring,red)", "psm1", "red") is None


def test_two_rings_on_one_peg_are_refused():
    sa = situation({"red": DEFAULT_PEGS["grey1"], "blue": (DEFAULT_PEGS["grey1"][0] + 0.001, DEFAULT_PEGS["grey1"][1])})
    with pytest.raises(InconsistentFactsError):
        sa.facts()

"""Faster execution, checked as behaviour in simulation (not as timing thresholds): a timed
gesture reaches its goal within tolerance, clear of the pegs and within the arms' joint speed
limits; a released arm's return home overlaps the other arm's next action while their tips
keep the clearance; in parallel mode an arm does not wait for the other's unrelated work.
Sensing is the simulator's ground truth (``oracle``) to keep each test to seconds."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest

from autosurg.awareness.geometry import grasp_transform
from autosurg.awareness.targets import grasp_target, peg_target
from autosurg.execution import SupervisorConfig, read_log, run_episode
from autosurg.execution.actions import approach_beside_peg
from autosurg.execution.episode import GroundTruthMonitor, arm_timing, gesture_library, instrument_clear, peg_obstacles
from autosurg.execution.executors import (
    ANGLE_TOLERANCE,
    POSITION_TOLERANCE,
    LineExecutor,
    MotionExecutor,
    TrackedArm,
    pose_error,
)
from autosurg.execution.faultspec import parse_faults
from autosurg.sim import SimWorld
from autosurg.sim.world import JOINT_SPEED
from autosurg.world import Pose, load_scenario, parse_scenario
from test_execution_paper_set import ASYMMETRIC

HANDOVER_ONE = """\
name: handover-one
description: the red ring lies on PSM2's half, its peg on PSM1's
arms: {psm1: left, psm2: right}
rings:
  red: {base: [0.045, 0.012]}
planning: {mode: parallel, optimize: false}
"""


class _NoLog:
    def write(self, *args, **kwargs) -> None:
        pass


def _run_motion(world, arm, gesture, goal, exclude, timed, tight=(), beside_peg=False):
    """Drive one gesture to ``goal`` (4, 4) among the scenario's pegs (the episodes' obstacle
    rule; with ``beside_peg`` the episodes' approach to a grasp beside a peg: the gesture to
    above it, then down); returns (seconds, executor, monitor, worst set-point clipping in
    joint steps, worst tracking error m)."""
    args = (
        TrackedArm(world.arms[arm]),
        copy.deepcopy(gesture_library(0)[gesture]),
        lambda: goal,
        peg_obstacles(world.scenario.pegs, set(exclude), set(tight)),
        gesture,
    )
    timing = arm_timing(world.arms_state[arm].kin) if timed else None
    ex = approach_beside_peg(*args, timing=timing) if beside_peg else MotionExecutor(*args, timing=timing)
    monitor = GroundTruthMonitor(world, _NoLog())
    st, t0, clipped, track = world.arms_state[arm], world.time, 0.0, 0.0
    while ex.tick(world.time, world.control_dt) == "running":
        world.step(control_steps=1)
        monitor(None)
        # after a control step the rate-limited set-point has caught up with the command
        # unless the command moved faster than the joints' speed limits
        clipped = max(clipped, float(np.max(np.abs(st.q_goal - st.q_set) / (JOINT_SPEED * world.control_dt))))
        cmd = (ex.current if beside_peg else ex).commanded
        if cmd is not None:
            track = max(track, float(np.linalg.norm(world.arms[arm].measured_pose().position - cmd[:3, 3])))
        assert world.time - t0 < 10.0
    return world.time - t0, ex, monitor, clipped, track


@pytest.mark.parametrize("target", ["ring", "peg"])
def test_a_timed_gesture_reaches_its_goal_clear_of_the_pegs_within_the_joint_limits(target):
    sc = load_scenario("c")
    ring = np.array([-0.045, -0.02, 0.0015])  # the blue ring, between the blue peg and grey2
    T_grasp, _ = grasp_target(ring, np.array([0.0, 0.0, 1.0]), sc.pegs)
    durations = {}
    for timed in (False, True):
        world = SimWorld(sc)
        if target == "ring":
            gesture, goal, exclude = "move_ring", T_grasp, ()
        else:  # carry the ring to the blue peg: start at the grasp, the target peg left out
            world.arms["psm1"].servo_pose(Pose.from_matrix(T_grasp))
            world.arms["psm1"].close_jaw()  # as on a ring: open jaws would sweep the peg's top
            world.step(1.5)
            T_ring = np.eye(4)
            T_ring[:3, 3] = ring
            gesture, exclude = "move_peg", ("blue",)
            goal = peg_target(sc.pegs["blue"], T_grasp, np.linalg.inv(T_grasp) @ T_ring)
        seconds, ex, monitor, clipped, track = _run_motion(world, "psm1", gesture, goal, exclude, timed)
        durations[timed] = seconds
        dp, da = pose_error(world.arms["psm1"].measured_pose().as_matrix(), goal)
        assert ex.status == "done" and dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE
        assert monitor.peg_contacts == [] and monitor.min_peg_clearance > 0.001
        assert clipped <= 1.0 + 1e-6  # never commanded faster than a joint can follow
        assert track < 0.003  # within the pegs' 4 mm obstacle margin
    # faster than the demonstrations (the untimed run lasts their learned duration)
    assert ex.law is not None and durations[True] < min(durations[False], gesture_library(0)[gesture].duration)


@pytest.mark.parametrize("clearance", [0.010, 0.030])
def test_the_retreat_overlaps_the_other_arms_next_action_keeping_the_clearance(clearance, tmp_path):
    res = run_episode(
        parse_scenario(HANDOVER_ONE, source="handover-one"),
        seed=0,
        oracle=True,
        out_dir=tmp_path,
        report=False,
        config=SupervisorConfig(arm_clearance=clearance),
    )
    assert res.success, res.reason
    s = res.safety
    assert s["min_tip_distance_mm"] >= 5.0 and s["joint_limit_violations"] == 0 and s["peg_contacts"] == []
    o = res.outcome
    acts = {a.atom: a for a in o.actions if not a.helper}
    # the plan's meaning is kept: the hand-over grasp after the ring reached the centre, the
    # release after the grasp, the placement after the release
    assert acts["move(psm2,center)"].t1 <= acts["grasp(psm1,ring,red)"].t0
    assert (
        acts["grasp(psm1,ring,red)"].t1
        <= acts["release(psm2)"].t0
        <= acts["release(psm2)"].t1
        <= acts["move(psm1,peg,red)"].t0
    )
    retreat = next(r for r in o.retreats if r.arm == "psm2")
    place = acts["move(psm1,peg,red)"]
    t0, t1 = max(retreat.t0, place.t0), min(retreat.t1, place.t1)
    assert retreat.status == "done" and t1 - t0 > 0.1  # PSM2 went home while PSM1 carried the ring
    traj = o.trajectory
    t = traj["t"]
    during = (t >= t0) & (t <= t1)
    p1, p2 = traj["psm1_measured"][during], traj["psm2_measured"][during]
    v1 = np.linalg.norm(np.diff(p1, axis=0), axis=1) / np.diff(t[during])
    v2 = np.linalg.norm(np.diff(p2, axis=0), axis=1) / np.diff(t[during])
    assert np.sum((v1 > 0.005) & (v2 > 0.005)) > 10  # both tips really moved at once
    gap = float(np.min(np.linalg.norm(p1 - p2, axis=1)))
    assert gap >= max(0.005, clearance - 0.002)  # the clearance, less the arms' tracking error
    waited = [r for r in read_log(res.log_path) if r["event"] == "observation" and "waits" in r.get("message", "")]
    if clearance > 0.02:  # the start 20 mm from PSM2's lifted jaws is too close: PSM1 waited
        assert waited and place.t0 > retreat.t0


def test_parallel_actions_do_not_wait_for_an_unrelated_slower_arm():
    # PSM1 extracts the red ring from a grey peg (a grasp, then a lift) while PSM2 transfers
    # the green ring: PSM2's later steps start while PSM1 is still busy with earlier ones
    res = run_episode(parse_scenario(ASYMMETRIC, source="asym"), seed=0, oracle=True, report=False)
    assert res.success, res.reason
    acts = [a for a in res.outcome.actions if not a.helper]
    ahead = [
        (y.atom, x.atom)
        for x in acts
        for y in acts
        if x.arm == "psm1" and y.arm == "psm2" and x.step < y.step and y.t0 < x.t1 - 0.05
    ]
    assert ahead, [(a.step, a.atom, a.t0, a.t1) for a in acts]
    # each arm still did its own actions in the plan's order
    for arm in ("psm1", "psm2"):
        mine = [a for a in acts if a.arm == arm]
        assert [a.step for a in mine] == sorted(a.step for a in mine)
        assert all(b.t0 >= a.t1 for a, b in itertools.pairwise(mine))


#: The yellow ring sits on the green peg (random scenario 4, where it was seen).
RING_ON_A_PEG = """\
name: ring-on-peg
description: the yellow ring sits on the green peg
arms: {psm1: left, psm2: right}
rings:
  yellow: {peg: green}
planning: {mode: sequential, optimize: false}
"""


@pytest.mark.parametrize("rule", ["tight", "excluded"])
def test_the_approach_to_a_ring_on_a_peg_keeps_off_the_peg(rule):
    # PSM2 heads for the ring from the hand-over point (where it released the ring before),
    # so the grasp point lies beyond the peg. The peg stays an obstacle, with a small margin
    # and a dynamic potential (the grasp point is 5 mm from its surface), and the gesture
    # ends above the grasp point, clear of the peg's top, from where the tool comes straight
    # down (the episodes' approach beside a peg): the whole instrument keeps off the peg and
    # reaches its goal. Leaving the peg out (the rule before) touched its top; the gesture
    # straight to the grasp point clipped the top's edge with the open inner jaw.
    sc = parse_scenario(RING_ON_A_PEG, source="ring-on-peg")
    # the instrument's bodies (40 deg jaws, as a grasp beside a peg needs; the ghost's open
    # 60 deg would reach into the peg however the approach runs)
    world = SimWorld(sc, realism="ideal-contact")
    start = grasp_transform(np.array([0.0, 0.0, 0.055]), np.array([0.0, 0.0, 1.0]), 0.0)
    world.arms["psm2"].servo_pose(Pose.from_matrix(start))
    world.step(1.5)
    peg = np.array([*sc.pegs["green"], 0.0015])
    kin = world.arms_state["psm2"].kin
    clear = instrument_clear(kin)  # the episodes' choice: the shaft and wrist clear of the pegs
    goal, _ = grasp_target(
        peg, np.array([0.0, 0.0, 1.0]), sc.pegs, reach=lambda T: kin.reachable(T) and clear(T, sc.pegs)
    )
    assert goal[0, 3] > peg[0] + 0.004  # beyond the peg, seen from the start
    tight, exclude = ({"green"}, ()) if rule == "tight" else ((), {"green"})
    _, ex, monitor, clipped, _ = _run_motion(
        world, "psm2", "move_ring", goal, exclude, True, tight, beside_peg=rule == "tight"
    )
    if rule == "excluded":
        assert monitor.peg_contacts, "the test's approach should cross the peg when the peg is left out"
        return
    dp, da = pose_error(world.arms["psm2"].measured_pose().as_matrix(), goal)
    assert ex.status == "done" and dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE
    # the instrument (shaft, wrist, jaws as modelled) never touches the peg
    assert monitor.peg_contacts == [] and monitor.min_peg_clearance > 0.0, monitor.peg_contacts
    assert clipped <= 1.0 + 1e-6


def test_a_gesture_held_off_its_goal_closes_the_gap_within_the_joint_limits():
    # a grasp point 6.5 mm from a peg's axis, the peg an obstacle with its usual 4 mm margin:
    # the potential holds the primitive off the goal until its budget runs out; the rest is
    # covered on a line the joints can follow (the arm once jumped the last millimetres)
    sc = load_scenario("c")
    world = SimWorld(sc)
    grey2 = np.array(sc.pegs["grey2"])
    goal = grasp_transform(np.array([grey2[0] + 0.0135, grey2[1], 0.0015]), np.array([0.0, 0.0, 1.0]), np.pi)
    assert np.hypot(*(goal[:2, 3] - grey2)) == pytest.approx(0.0065)
    _, ex, monitor, clipped, track = _run_motion(world, "psm1", "move_ring", goal, (), True)
    assert ex.dmp.status == "budget" and ex._closing is not None  # the case this test is about
    dp, da = pose_error(world.arms["psm1"].measured_pose().as_matrix(), goal)
    assert ex.status == "done" and dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE
    assert clipped <= 1.0 + 1e-6 and track < 0.003


@pytest.mark.parametrize("take_over", [False, True])
def test_a_gesture_taking_over_a_retreat_under_way_stays_within_the_joint_limits(take_over):
    # complete, step 10: PSM2's return home after releasing yellow is cut short when the
    # hand-over sends it to the centre. The measured pose of a moving arm lags its command by
    # more than the joints move in a cycle, so a gesture starting there set the joints back
    # too fast; it starts from the retreat's last command instead.
    sc = load_scenario("complete")
    world = SimWorld(sc)
    arm = TrackedArm(world.arms["psm2"])
    st, timing = world.arms_state["psm2"], arm_timing(world.arms_state["psm2"].kin)
    home = arm.measured_pose().as_matrix()
    above_yellow = grasp_transform(np.array([*sc.pegs["yellow"], 0.045]), np.array([0.0, 0.0, 1.0]), 0.0)
    arm.servo_pose(Pose.from_matrix(above_yellow))
    world.step(1.5)
    retreat = LineExecutor(arm, home, None, "psm2 returns home", timing=timing)
    t0 = world.time
    while retreat.duration is None or world.time - t0 < 0.4 * retreat.duration:  # cut at speed
        retreat.tick(world.time, world.control_dt)
        world.step(control_steps=1)
    goal = grasp_transform(np.array([0.006, 0.0, 0.04]), np.array([1.0, 0.0, 0.0]), 0.0)
    ex = MotionExecutor(
        arm, copy.deepcopy(gesture_library(0)["move_ring"]), lambda: goal, [], "to the centre", timing=timing
    )
    if take_over:
        ex.start_from(retreat.commanded)
    clipped = 0.0  # the command's lead over the set-point, in joint steps, before the set-point moves
    while ex.tick(world.time, world.control_dt) == "running":
        clipped = max(clipped, float(np.max(np.abs(st.q_goal - st.q_set) / (JOINT_SPEED * world.control_dt))))
        world.step(control_steps=1)
        assert world.time - t0 < 10.0
    dp, da = pose_error(world.arms["psm2"].measured_pose().as_matrix(), goal)
    assert ex.status == "done" and dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE
    if take_over:
        assert clipped <= 1.0 + 1e-9
    else:
        assert clipped > 1.0, "the case this test is about: starting at the measured pose outruns the joints"


#: The green ring on the grey2 peg slips out of PSM1's jaws during the extraction and falls
#: back onto the peg (random realism scenario 8 at seed 0, where the re-approach touched it).
SLIP_BESIDE_A_PEG = """\
name: slip-beside-peg
arms: {psm1: left, psm2: right}
rings:
  green: {peg: grey2}
planning: {mode: sequential, optimize: false}
"""


def test_a_tool_left_low_beside_a_peg_leaves_it_straight_up():
    # after the slip the tool stands low beside the peg, its jaws opened there; the next
    # approach starts with a straight lift clear of the peg's top, then comes down beside
    # it: without the lift the gesture swept the jaws into the peg
    res = run_episode(
        parse_scenario(SLIP_BESIDE_A_PEG, source="slip-beside-peg"),
        seed=0,
        oracle=True,
        report=False,
        realism="ideal-contact",
        faults=parse_faults("slip@grasp:ring=green,delay=0.1", "slip-beside-peg"),
    )
    assert res.success, res.reason
    assert [f["kind"] for f in res.outcome.failures] == ["ring_fallen"]
    assert res.safety["peg_contacts"] == [], res.safety["peg_contacts"]

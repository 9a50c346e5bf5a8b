"""The ROS link without a master: CRTK messages, conversions, the CRTK arm, the watchdog,
the clock, and the sim node driven through the in-memory transport."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from ros_support import require_ros

require_ros()

from autosurg.ros import JAW_CLOSED, CrtkArm, Loopback, RobotNotReady, StaleReadings, WallClock, Watchdog, message_class  # noqa: E402
from autosurg.ros.convert import image_msg, msg_image, msg_pose, pose_msg  # noqa: E402
from autosurg.world import Pose  # noqa: E402

#: MD5 of crtk_msgs/OperatingState as generated from the upstream crtk_msgs 1.3 definition
#: (collaborative-robotics/crtk_msgs msg/OperatingState.msg): a dVRK's publisher checks it.
CRTK_OPERATING_STATE_MD5 = "b1bd4021639d9d9c5fbfff78d6ff3158"


def _rot_z(a: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    return T


def test_crtk_messages_match_the_crtk_definitions_and_round_trip():
    from io import BytesIO

    OpState = message_class("crtk_msgs/OperatingState")
    assert OpState._type == "crtk_msgs/OperatingState" and OpState._md5sum == CRTK_OPERATING_STATE_MD5
    m = OpState(state="ENABLED", is_homed=True, is_busy=False)
    buf = BytesIO()
    m.serialize(buf)
    back = OpState().deserialize(buf.getvalue())
    assert (back.state, back.is_homed, back.is_busy) == ("ENABLED", True, False)
    S = message_class("crtk_msgs/StringStamped")
    assert [f for f in S.__slots__] == ["header", "string"]
    with pytest.raises(ValueError, match="crtk_msgs type"):
        message_class("crtk_msgs/CartesianImpedance")


def test_pose_and_image_conversions():
    tr = Loopback()
    T = _rot_z(0.7)
    T[:3, 3] = [0.01, -0.02, 0.03]
    msg = pose_msg(tr, T, 12.5, "world")
    # ROS order (x, y, z, w): a rotation about z by 0.7 rad
    o = msg.pose.orientation
    assert o.x == pytest.approx(0) and o.z == pytest.approx(math.sin(0.35)) and o.w == pytest.approx(math.cos(0.35))
    assert np.allclose(msg_pose(msg).as_matrix(), T) and tr.seconds(msg.header.stamp) == pytest.approx(12.5)
    depth_mm = np.array([[0, 200], [1500, 65535]], np.uint16)
    out = msg_image(image_msg(tr, depth_mm, 0.0, "c", "16UC1"))
    assert out.dtype == np.float32 and np.allclose(out, depth_mm / 1000.0)
    rgb = np.random.default_rng(0).integers(0, 255, (3, 4, 3), dtype=np.uint8)
    assert np.array_equal(msg_image(image_msg(tr, rgb, 0.0, "c", "rgb8")), rgb)
    bad = image_msg(tr, rgb, 0.0, "c", "rgb8")
    bad.encoding = "yuv422"
    with pytest.raises(ValueError, match="encoding"):
        msg_image(bad)


def test_the_publishers_quaternion_is_the_robust_conversions_on_every_branch():
    from scipy.spatial.transform import Rotation

    from autosurg.ros.convert import rotation_quaternion
    from autosurg.world.rotations import matrix_to_quaternion

    rng = np.random.default_rng(3)
    # random rotations, and half-turns about each axis (each of Shepperd's four branches)
    half_turns = [np.diag(d).astype(float) for d in ((1, -1, -1), (-1, 1, -1), (-1, -1, 1))]
    Rs = list(Rotation.random(200, random_state=4).as_matrix()) + half_turns
    for R in Rs:
        q = np.array(rotation_quaternion(R))
        ref = matrix_to_quaternion(R)  # SVD projection + scipy, w >= 0
        assert np.allclose(q, ref, atol=1e-12) or (abs(ref[0]) < 1e-12 and np.allclose(q, -ref, atol=1e-12))
    # not orthonormal (a rotation read back from a text log): the robust path's projection
    R = Rs[0] + rng.normal(0, 1e-4, (3, 3))
    assert np.allclose(rotation_quaternion(R), matrix_to_quaternion(R), atol=1e-15)


def test_command_intervals_tell_a_late_cycle_from_a_cycle_without_a_goal():
    from autosurg.execution.ros_episode import command_intervals

    # step() returned at these wall times; the cycle from 30 ms overran to 60 ms
    steps = [0.010, 0.020, 0.030, 0.060, 0.070, 0.080, 0.090, 0.100]
    # a goal 2 ms into the cycles after 10, 20, 30, 60 ms; none in the cycle after 70 ms (the
    # supervisor waited), then after 80 and 90 ms, with a perception pause in the last interval
    sent = [0.012, 0.022, 0.032, 0.062, 0.082, 0.092]
    periods, dwells = command_intervals(sent, steps, [(0.085, 0.088)])
    assert np.allclose(periods, [0.010, 0.010, 0.030])  # the overrun cycle is a (late) period
    assert np.allclose(dwells, [0.020])  # the cycle without a goal is no period
    assert command_intervals([0.5], steps, [])[0].size == 0


class FakeRobot:
    """A minimal CRTK responder on a Loopback: readings on demand, state commands obeyed."""

    def __init__(self, tr: Loopback, ns: str = "/PSM1") -> None:
        self.tr, self.ns = tr, ns
        self.state, self.homed = "DISABLED", False
        self.goals: list = []
        self.holds = 0
        self.pub = {
            t: tr.publisher(f"{ns}/{t}", k, latch=(t == "operating_state"))
            for t, k in (
                ("measured_cp", "geometry_msgs/PoseStamped"),
                ("measured_js", "sensor_msgs/JointState"),
                ("jaw/measured_js", "sensor_msgs/JointState"),
                ("operating_state", "crtk_msgs/OperatingState"),
            )
        }
        tr.subscribe(f"{ns}/state_command", "crtk_msgs/StringStamped", self._command)
        tr.subscribe(f"{ns}/servo_cp", "geometry_msgs/PoseStamped", self.goals.append)
        tr.subscribe(f"{ns}/hold", "std_msgs/Empty", self._hold)

    def _hold(self, msg) -> None:
        self.holds += 1

    def _command(self, msg) -> None:
        if msg.string == "enable":
            self.state = "ENABLED"
        elif msg.string == "home" and self.state == "ENABLED":
            self.homed = True
        self.send_state()

    def send_state(self) -> None:
        m = message_class("crtk_msgs/OperatingState")(state=self.state, is_homed=self.homed, is_busy=False)
        self.pub["operating_state"](m)

    def readings(self, T_base_tip: np.ndarray) -> None:
        from autosurg.ros.convert import joint_msg

        now = time.time()
        self.pub["measured_cp"](pose_msg(self.tr, T_base_tip, now, "base"))
        self.pub["measured_js"](joint_msg(self.tr, np.zeros(6), now))
        self.pub["jaw/measured_js"](joint_msg(self.tr, [0.5], now))


def test_crtk_arm_needs_enable_and_home_and_maps_frames():
    tr = Loopback()
    robot = FakeRobot(tr)
    T_world_base = _rot_z(math.pi / 2)
    T_world_base[:3, 3] = [0.1, 0.0, 0.2]
    arm = CrtkArm(tr, "psm1", "/PSM1", T_world_base)
    T_base_tip = np.eye(4)
    T_base_tip[:3, 3] = [0.01, 0.02, -0.1]
    robot.send_state()
    robot.readings(T_base_tip)
    # the reading in the world frame: T_world_base x measured_cp
    assert np.allclose(arm.measured_pose().position, (T_world_base @ T_base_tip)[:3, 3])
    with pytest.raises(RobotNotReady, match="DISABLED, not homed"):
        arm.servo_pose(arm.measured_pose())
    arm.enable(timeout=1.0)
    with pytest.raises(RobotNotReady, match="ENABLED, not homed"):
        arm.close_jaw()
    arm.home(timeout=1.0)
    goal = Pose(np.array([0.1, 0.01, 0.1]))
    arm.servo_pose(goal)
    # the goal is sent in the measured_cp frame: world goal = T_world_base x sent
    sent = msg_pose(robot.goals[-1]).as_matrix()
    assert np.allclose(T_world_base @ sent, goal.as_matrix())
    arm.close_jaw()
    jaw = [m for t, m in tr.sent if t == "/PSM1/jaw/move_jp"][-1]
    assert jaw.position[0] == pytest.approx(JAW_CLOSED) and JAW_CLOSED < 0


def test_enable_times_out_with_a_clear_error_when_nobody_answers():
    tr = Loopback()
    arm = CrtkArm(tr, "psm2", "/PSM2")
    with pytest.raises(
        RobotNotReady, match=r"/PSM2 did not become ENABLED within 0.2 s \(no operating_state received\)"
    ):
        arm.enable(timeout=0.2)
    with pytest.raises(StaleReadings, match="no reading on /PSM2/measured_cp"):
        arm.wait_for_readings(timeout=0.05)


def test_watchdog_stops_after_three_cycles_without_readings_and_not_before():
    last = {"t": 100.0}
    holds = []
    wd = Watchdog({"/PSM1": lambda: last["t"]}, limit=0.03, on_trip=(lambda: holds.append(1),), poll=0.002)
    for k in range(15):  # readings every 10 ms, checks every 2 ms: never stale
        now = 100.0 + 0.002 * k
        if k % 5 == 0:
            last["t"] = now
        assert not wd.poll_once(now)
    wd.check()
    t_last = last["t"]
    now = 100.03
    while not wd.poll_once(now):
        now += 0.002
    # tripped at the first check past the 30 ms limit, with the hold sent once
    assert now == pytest.approx(t_last + 0.03 + 0.002, abs=1e-9) and holds == [1]
    assert 0 <= wd.stop_latency() < 0.05
    with pytest.raises(StaleReadings, match=r"/PSM1 readings stopped: none for 32 ms \(limit 30 ms, 3 cycles\)"):
        wd.check()


def test_watchdog_does_not_blame_the_robot_for_its_own_stall():
    last = {"t": 0.0}
    wd = Watchdog({"/PSM1": lambda: last["t"]}, limit=0.03, poll=0.002)
    assert not wd.poll_once(0.002)
    # this process stalled 80 ms: the readings of meanwhile still wait in the sockets
    assert not wd.poll_once(0.082) and wd.self_stalls == 1
    last["t"] = 0.0835  # the subscriber threads took them in
    assert not wd.poll_once(0.084)
    # a real silence after the grace is still caught
    t = 0.084
    while not wd.poll_once(t):
        t += 0.002
    assert t > 0.0835 + 0.03


def test_watchdog_waits_for_readings_unread_here_but_not_beyond_its_allowance():
    last = {"t": 0.0}
    waiting = {"now": True}
    holds = []
    wd = Watchdog(
        {"/PSM1": lambda: last["t"]},
        limit=0.03,
        on_trip=(lambda: holds.append(1),),
        poll=0.002,
        pending={"/PSM1": lambda: waiting["now"]},
        lag_allowance=0.04,
    )
    # readings wait in this process's socket: past the 30 ms limit, no stop, up to 30 + 40 ms
    for k in range(1, 35):
        assert not wd.poll_once(0.002 * k), k
    assert wd.receive_lags == 34 - 15 and holds == []
    # still "waiting" beyond limit + allowance (a subscriber thread that never reads): stop
    assert wd.poll_once(0.072) and holds == [1]
    assert 0.04 <= wd.stop_latency() < 0.05  # within the 50 ms of the limit
    # nothing waiting: the stop comes at the limit, as without the check
    last["t"], waiting["now"] = 0.0, False
    wd2 = Watchdog({"/PSM1": lambda: last["t"]}, limit=0.03, poll=0.002, pending={"/PSM1": lambda: waiting["now"]})
    k = 0
    while not wd2.poll_once(0.002 * k):
        k += 1
    assert k == 16 and wd2.receive_lags == 0  # the first check past 30 ms


def test_watchdog_armed_late_gives_the_readings_a_grace_then_judges():
    last = {"t": 0.0}  # the last reading came at 0, the watchdog is armed at 0.1 s
    wd = Watchdog({"/PSM1": lambda: last["t"]}, limit=0.03, poll=0.002, grace=0.02)
    wd.arm(0.1)
    checks = [0.101 + 0.002 * k for k in range(30)]  # every 2 ms
    tripped = [t for t in checks if wd.poll_once(t)]
    assert tripped[0] == pytest.approx(0.121)  # none came: judged, and stopped, once the grace is over
    wd2 = Watchdog({"/PSM1": lambda: last["t"]}, limit=0.03, poll=0.002, grace=0.02)
    wd2.arm(0.1)
    last["t"] = 0.1045  # the waiting readings were taken in: judged as usual from then on
    tripped = [t for t in checks if wd2.poll_once(t)]
    assert tripped[0] == pytest.approx(0.135)  # the first check past 0.1045 + 30 ms


def test_wall_clock_stands_still_while_paused():
    clock = WallClock(0.01)
    clock.step()
    t0 = clock.time
    with clock.paused():
        time.sleep(0.05)
        assert clock.time == pytest.approx(t0, abs=2e-3)
    assert clock.time - t0 < 0.01 + 5e-3  # the 50 ms pause did not count
    clock.step()
    assert len(clock.pauses) == 1 and len(clock.periods(exclude_pauses=True)) == 0
    assert len(clock.periods(exclude_pauses=False)) == 1


def test_sim_node_serves_a_dvrk_that_follows_servo_cp():
    """The node over the in-memory transport: enable and home through state_command, then a
    servo_cp 4 mm away moves the simulator's true tool tip there (ground truth)."""
    from autosurg.execution import parse_faults
    from autosurg.ros.sim_node import SimNode
    from autosurg.sim import SimWorld
    from autosurg.world import load_scenario

    world = SimWorld(load_scenario("a"), seed=0, realism="ideal")
    tr = Loopback()
    node = SimNode(world, tr, camera_period=0.0, parse_faults=lambda spec: parse_faults(spec, "a"))
    arm = CrtkArm(tr, "psm1", "/PSM1")
    th = threading.Thread(target=node.run, kwargs={"duration": 5.0}, daemon=True)
    th.start()
    try:
        arm.wait_for_readings(2.0)
        assert arm.operating_state == ("DISABLED", False, False)
        with pytest.raises(RobotNotReady):
            arm.servo_pose(arm.measured_pose())
        # the node refuses a goal of a disabled arm too (sent by someone else)
        tr.publisher("/PSM1/servo_cp", "geometry_msgs/PoseStamped")(pose_msg(tr, np.eye(4), time.time(), "world"))
        t_end = time.time() + 1.0
        while node.ignored == 0 and time.time() < t_end:
            time.sleep(0.01)
        assert node.ignored == 1
        arm.enable(2.0)
        arm.home(2.0)
        start = arm.measured_pose()
        assert arm.frame_id == "world" and np.linalg.norm(start.position - world.tool_tip("psm1")[:3, 3]) < 1e-3
        goal = Pose(start.position + np.array([0.004, 0.0, 0.0]), start.quaternion)
        t_end = time.time() + 1.5
        while time.time() < t_end and np.linalg.norm(world.tool_tip("psm1")[:3, 3] - goal.position) > 2e-4:
            arm.servo_pose(goal)
            time.sleep(0.01)
        assert np.linalg.norm(world.tool_tip("psm1")[:3, 3] - goal.position) < 2e-4
        local = [m for t, m in tr.sent if t == "/PSM1/local/measured_cp"][-1]
        # measured_cp = base x local/measured_cp, the base being the arm's remote centre
        T_rcm = world.layout.T_world_rcm["psm1"]
        assert np.allclose(T_rcm @ msg_pose(local).as_matrix(), arm.measured_pose().as_matrix(), atol=1e-9)
        # a fault through /sim/fault, its time counted from now: frames dropped from 0.1 s on
        msg = message_class("crtk_msgs/StringStamped")()
        msg.string = "drop_frames@0.1:duration=5"
        t_sent = world.time
        tr.publisher("/sim/fault", "crtk_msgs/StringStamped")(msg)
        t_end = time.time() + 2.0
        while not world.frame_dropped() and time.time() < t_end:
            time.sleep(0.01)
        assert world.frame_dropped() and world.faults.log[-1].kind == "drop_frames"
        assert world.faults.log[-1].time >= t_sent + 0.1 - 1e-9
        msg.string = "wobble@1"
        tr.publisher("/sim/fault", "crtk_msgs/StringStamped")(msg)
        t_end = time.time() + 1.0
        while not any("refused" in m for m in node.fault_messages) and time.time() < t_end:
            time.sleep(0.01)
        assert any("refused fault 'wobble@1'" in m for m in node.fault_messages)
    finally:
        node.stop()
        th.join(3.0)
    assert node.ignored == 1  # only the goal sent before enable and home

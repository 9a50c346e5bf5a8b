"""Action executors: per-cycle state machines that drive one arm through interfaces.Arm.

Every executor has ``tick(t, dt) -> status`` ("running", "done" or "failed") called once per
control cycle after the arms were measured, and ``failure`` (a sentence) when it failed.
Motions are servoed every control cycle: a learned gesture (:class:`MotionExecutor`, a
Cartesian DMP with pegs as obstacles and an online goal), a straight minimum-jerk line
(:class:`LineExecutor`: extraction lifts, retreats), or a jaw command (:class:`JawExecutor`).
Each has a simulated-time budget.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

import numpy as np

from autosurg.world import InputError, Pose

#: A motion is done when the measured tip is this close to its goal (m, rad) ...
POSITION_TOLERANCE = 0.0006
ANGLE_TOLERANCE = math.radians(2.0)
#: ... or, after the primitive ended, once this much time passed (s).
SETTLE_BUDGET = 1.0


def pose_of(T: np.ndarray, like: np.ndarray | None = None) -> Pose:
    """Pose of a transform; the quaternion sign follows ``like`` (4,) when given, so that a
    primitive never turns the long way round the double cover."""
    p = Pose.from_matrix(T)
    if like is not None and float(np.dot(p.quaternion, like)) < 0:
        return Pose(p.position, -p.quaternion)
    return p


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) difference of two transforms."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1.0) / 2.0
    return dp, float(math.acos(min(1.0, max(-1.0, c))))


class _Base:
    def __init__(self, arm: Any, label: str) -> None:
        self.arm = arm
        self.label = label
        self.status = "running"
        self.failure = ""
        self.t0: float | None = None
        self.commanded: np.ndarray | None = None  # last commanded T_world_tip

    def _servo(self, T: np.ndarray) -> bool:
        try:
            self.arm.servo_pose(Pose.from_matrix(T))
        except InputError as exc:  # IKError: out of reach / joint limits
            self.status, self.failure = "failed", f"{self.label}: commanded pose refused ({exc})"
            return False
        self.commanded = T
        return True


class MotionExecutor(_Base):
    """A learned gesture from the measured pose to a goal, the goal re-evaluated online.

    Parameters
    ----------
    arm : interfaces.Arm
    dmp : CartesianDMP (reset here)
    goal : callable() -> T_world_tip (4, 4), evaluated every cycle (the target may move)
    obstacles : list of Superquadric (pegs; the target peg left out)
    tau : duration (s), default the primitive's learned duration
    substeps : DMP integration substeps per control cycle
    """

    def __init__(self, arm: Any, dmp: Any, goal: Callable[[], np.ndarray], obstacles: list, label: str,
                 tau: float | None = None, substeps: int = 5) -> None:
        super().__init__(arm, label)
        self.dmp, self.goal_fn, self.obstacles, self.tau, self.substeps = dmp, goal, obstacles, tau, substeps
        self.goal_T: np.ndarray | None = None
        self.ended_at: float | None = None

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        goal_T = self.goal_fn()
        if self.t0 is None:
            self.t0 = t
            start = self.arm.measured_pose()
            self.goal_T = goal_T
            self.dmp.reset(start, pose_of(goal_T, start.quaternion), tau=self.tau, obstacles=self.obstacles)
            self._q_ref = start.quaternion
        new_goal = None
        if np.linalg.norm(goal_T[:3, 3] - self.goal_T[:3, 3]) > 2e-4 or pose_error(goal_T, self.goal_T)[1] > 1e-3:
            self.goal_T = goal_T
            new_goal = pose_of(goal_T, self.dmp.q)
        res = self.dmp.step(dt, goal=new_goal, substeps=self.substeps)
        if res.done:
            if self.ended_at is None:
                self.ended_at = t
            T = self.goal_T  # hold the goal exactly while the joints catch up
        else:
            T = Pose(res.position, res.quaternion).as_matrix()
        if not self._servo(T):
            return self.status
        if self.ended_at is not None:
            dp, da = pose_error(self.arm.measured_pose().as_matrix(), self.goal_T)
            if (dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE) or t - self.ended_at > SETTLE_BUDGET:
                self.status = "done"
        return self.status


def min_jerk(u: float) -> float:
    """Minimum-jerk time law s(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


class LineExecutor(_Base):
    """Straight line (position) and slerp (orientation) on a minimum-jerk law, to a goal
    transform given or computed (callable) at the first tick."""

    def __init__(self, arm: Any, goal: np.ndarray | Callable[[], np.ndarray], duration: float, label: str) -> None:
        super().__init__(arm, label)
        self.goal, self.duration = goal, float(duration)

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        if self.t0 is None:
            self.t0 = t
            self.T0 = self.commanded_start()
            self.T1 = self.goal() if callable(self.goal) else self.goal
            q0 = Pose.from_matrix(self.T0).quaternion
            q1 = pose_of(self.T1, q0).quaternion
            self.q0, self.q1 = q0, q1
        s = min_jerk((t - self.t0 + dt) / self.duration)
        p = (1 - s) * self.T0[:3, 3] + s * self.T1[:3, 3]
        q = _slerp(self.q0, self.q1, s)
        if not self._servo(Pose(p, q).as_matrix()):
            return self.status
        if t - self.t0 + dt >= self.duration:
            dp, _ = pose_error(self.arm.measured_pose().as_matrix(), self.T1)
            if dp < 3 * POSITION_TOLERANCE or t - self.t0 > self.duration + SETTLE_BUDGET:
                self.status = "done"
        return self.status

    def commanded_start(self) -> np.ndarray:
        return self.arm.measured_pose().as_matrix()


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    d = float(np.dot(q0, q1))
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(min(1.0, d))
    return (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)


class JawExecutor(_Base):
    """Open or close the jaw; done when the measured angle has stopped moving (or the budget)."""

    def __init__(self, arm: Any, close: bool, label: str, budget: float = 0.6) -> None:
        super().__init__(arm, label)
        self.close, self.budget = close, budget
        self._last = None
        self._still = 0

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        if self.t0 is None:
            self.t0 = t
            (self.arm.close_jaw if self.close else self.arm.open_jaw)()
        a = self.arm.jaw_angle()
        if self._last is not None and abs(a - self._last) < math.radians(0.1):
            self._still += 1
        else:
            self._still = 0
        self._last = a
        if (t - self.t0 > 0.08 and self._still >= 4) or t - self.t0 > self.budget:
            self.status = "done"
        return self.status


class Sequence:
    """Executors run one after the other; ``on_done[i]`` (optional) runs when the i-th ends."""

    def __init__(self, parts: list, on_done: dict[int, Callable[[], None]] | None = None) -> None:
        self.parts, self.on_done = parts, on_done or {}
        self.i = 0
        self.status = "running"
        self.failure = ""

    @property
    def current(self) -> Any:
        return self.parts[min(self.i, len(self.parts) - 1)]

    def tick(self, t: float, dt: float) -> str:
        while self.status == "running":
            st = self.parts[self.i].tick(t, dt)
            if st == "failed":
                self.status, self.failure = "failed", self.parts[self.i].failure
            elif st == "done":
                cb = self.on_done.get(self.i)
                if cb is not None:
                    cb()
                self.i += 1
                if self.i >= len(self.parts):
                    self.status = "done"
                    continue
            break
        return self.status


class TrackedArm:
    """An interfaces.Arm proxy that remembers the last jaw and pose commands and times the
    servo calls (the supervisor's arms)."""

    def __init__(self, arm: Any) -> None:
        self._arm = arm
        self.name = arm.name
        self.jaw_closed = arm.jaw_angle() < math.radians(30.0)
        self.servo_time = 0.0
        self.last_command: np.ndarray | None = None

    def measured_pose(self):
        return self._arm.measured_pose()

    def servo_pose(self, pose) -> None:
        t0 = time.perf_counter()
        try:
            self._arm.servo_pose(pose)
        finally:
            self.servo_time += time.perf_counter() - t0
        self.last_command = pose.as_matrix()

    def jaw_angle(self) -> float:
        return self._arm.jaw_angle()

    def open_jaw(self) -> None:
        self.jaw_closed = False
        self._arm.open_jaw()

    def close_jaw(self) -> None:
        self.jaw_closed = True
        self._arm.close_jaw()


__all__ = ["JawExecutor", "LineExecutor", "MotionExecutor", "Sequence", "TrackedArm", "min_jerk", "pose_error", "pose_of"]

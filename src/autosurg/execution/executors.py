"""Action executors: per-cycle state machines that drive one arm through interfaces.Arm.

Every executor has ``tick(t, dt) -> status`` ("running", "done" or "failed") called once per
control cycle after the arms were measured, and ``failure`` (a sentence) when it failed.
Motions are servoed every control cycle: a learned gesture (:class:`MotionExecutor`, a
Cartesian DMP with pegs as obstacles and an online goal), a straight minimum-jerk line
(:class:`LineExecutor`: extraction lifts, retreats), or a jaw command (:class:`JawExecutor`).
Each has a simulated-time budget.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from autosurg.world import InputError, Pose

from .timing import slerp

#: A motion is done when the measured tip is this close to its goal (m, rad) ...
POSITION_TOLERANCE = 0.0006
ANGLE_TOLERANCE = math.radians(2.0)
#: ... or, after the primitive ended, once this much time passed (s).
SETTLE_BUDGET = 1.0
#: Duration of the line closing the gap to the goal when a primitive without a timing ran out
#: of its budget short of it (s).
CLOSING_S = 0.3
#: A timed gesture is timed again when its goal moved this far from the one it was timed for (m, rad).
RETIME_DISTANCE = 0.002
RETIME_ANGLE = math.radians(3.0)
#: Sampling of predicted paths for the clearance checks: normalised time step, samples per line.
PATH_STEP = 0.01
PATH_SAMPLES = 11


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


class Executor(Protocol):
    """What the scheduler and an action run drive: ticked every control cycle until it is
    done or failed (``failure`` says why), its tool-tip path still to come (n, 3) for the
    clearance checks (``moves``: False when the tip stays where it is), and the take-over of
    a moving arm from a cut-short motion's last command (:meth:`_Base.start_from`)."""

    status: str
    failure: str
    moves: bool

    def tick(self, t: float, dt: float) -> str: ...

    def predicted_path(self) -> np.ndarray: ...

    def start_from(self, T: np.ndarray) -> None: ...


class _Base:
    #: whether the executor moves the tool tip (the clearance checks compare only motions)
    moves = True

    def __init__(self, arm: Any, label: str) -> None:
        self.arm = arm
        self.label = label
        self.status = "running"
        self.failure = ""
        self.t0: float | None = None
        self.commanded: np.ndarray | None = None  # last commanded T_world_tip
        self.start_T: np.ndarray | None = None  # set by start_from: where a cut-short motion left the command

    def start_from(self, T: np.ndarray) -> None:
        """Take over an arm whose motion was cut short while it moved: start from that
        motion's last command ``T`` (4, 4), world frame, not from the measured pose, which
        lags the command by the servo's tracking (commanding it would move the set-point
        back faster than the joints can follow)."""
        if self.t0 is None:
            self.start_T = np.array(T, dtype=float)

    def start_pose(self) -> Pose:
        """Where the motion starts: the measured pose, or the command it takes over."""
        return Pose.from_matrix(self.start_T) if self.start_T is not None else self.arm.measured_pose()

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

    With a ``timing`` the gesture runs on a time law (:mod:`.timing`): the path the DMP
    predicts from the start (pegs as obstacles) is timed as fast as the arm's limits allow,
    and timed again when the goal moves by more than :data:`RETIME_DISTANCE` /
    :data:`RETIME_ANGLE`; without one it lasts ``tau`` (default the learned duration).

    Parameters
    ----------
    arm : interfaces.Arm
    dmp : CartesianDMP (reset here)
    goal : callable() -> T_world_tip (4, 4), evaluated every cycle (the target may move)
    obstacles : list of Superquadric (pegs; the target peg left out)
    tau : duration (s) without a timing, default the primitive's learned duration
    substeps : DMP integration substeps per control cycle
    timing : ArmTiming or None
    goal_final : callable() -> bool; the motion is not done, however close, before the goal
        is final (the free arm of a hand-over waits to see where the ring is), or None
    """

    def __init__(
        self,
        arm: Any,
        dmp: Any,
        goal: Callable[[], np.ndarray],
        obstacles: list,
        label: str,
        tau: float | None = None,
        substeps: int = 5,
        timing: Any = None,
        goal_final: Callable[[], bool] | None = None,
    ) -> None:
        super().__init__(arm, label)
        self.dmp, self.goal_fn, self.obstacles, self.tau, self.substeps = dmp, goal, obstacles, tau, substeps
        self.timing, self.goal_final = timing, goal_final
        self.goal_T: np.ndarray | None = None
        self.ended_at: float | None = None  # when the primitive ended (the arm may still catch up)
        self.done_at: float | None = None  # when the measured tip reached the goal
        self.law: Any = None
        self._law_goal: np.ndarray | None = None
        self._settle_from = 0.0
        self._closing: tuple[float, np.ndarray, np.ndarray, float] | None = (
            None  # (t0, T0, q0, duration) of a closing line
        )

    def _begin(self, t: float, goal_T: np.ndarray) -> None:
        self.t0 = t
        start = self.start_pose()
        self.goal_T = goal_T
        self.dmp.reset(start, pose_of(goal_T, start.quaternion), tau=self.tau, obstacles=self.obstacles)
        if self.timing is not None:
            self._retime(None)
            # the DMP's own budget (3 tau) in the law's time, plus the time to catch up
            self.dmp.time_budget = 3.0 * max(self.law.duration, self.timing.limits.min_duration) + SETTLE_BUDGET

    @property
    def _target(self) -> np.ndarray:
        """The goal (4, 4) the gesture servos to, set at its first tick (every caller runs after it)."""
        if self.goal_T is None:
            raise RuntimeError(f"{self.label}: the gesture has no goal before its first tick.")
        return self.goal_T

    def _retime(self, rate0: float | None) -> None:
        tr = self.dmp.predict()
        self.law = self.timing.law(tr.t, tr.position, tr.quaternion, rate0)
        self._law_goal = self._target.copy()
        self.dmp.set_tau(1.0 / self.law.rate_at(self.dmp.u))

    def predicted_path(self) -> np.ndarray:
        """Tool-tip positions (n, 3) still to come (world frame): the DMP's prediction from
        its current state, or from the measured pose to the goal before the first tick, or
        the goal once the gesture ended."""
        if self.status != "running" or self.ended_at is not None:
            return (self.goal_T if self.goal_T is not None else self.goal_fn())[:3, 3][None].copy()
        if self.t0 is None:
            probe = copy.deepcopy(self.dmp)
            start = self.start_pose()
            goal_T = self.goal_fn()
            probe.reset(start, pose_of(goal_T, start.quaternion), tau=self.tau, obstacles=self.obstacles)
            return probe.predict(du=PATH_STEP).position
        return self.dmp.predict(du=PATH_STEP).position

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        goal_T = self.goal_fn()
        if self.t0 is None:
            self._begin(t, goal_T)
        if np.linalg.norm(goal_T[:3, 3] - self._target[:3, 3]) > 2e-4 or pose_error(goal_T, self._target)[1] > 1e-3:
            self.goal_T = goal_T
            self.dmp.set_goal(pose_of(goal_T, self.dmp.q))
            self._settle_from = t  # a goal moved after the primitive ended gets its own settling time
            if self.law is not None and self._law_goal is not None and self.dmp.status == "running":
                moved, turned = pose_error(goal_T, self._law_goal)
                if moved > RETIME_DISTANCE or turned > RETIME_ANGLE:
                    self._retime(1.0 / self.dmp.tau)
        if self.law is not None and self.dmp.status == "running":
            self.dmp.set_tau(1.0 / self.law.rate_at(self.dmp.u))
        res = self.dmp.step(dt, substeps=self.substeps)
        if res.done:
            if self.ended_at is None:
                self.ended_at = self._settle_from = t
                self._begin_closing(t, res)
            T = self._closing_pose(t)  # the goal, held exactly while the joints catch up
        else:
            T = Pose(res.position, res.quaternion).as_matrix()
        if not self._servo(T):
            return self.status
        if self.ended_at is not None and (self.goal_final is None or self.goal_final()):
            dp, da = pose_error(self.arm.measured_pose().as_matrix(), self._target)
            settle = SETTLE_BUDGET + (self._closing[3] if self._closing is not None else 0.0)
            if (dp < POSITION_TOLERANCE and da < ANGLE_TOLERANCE) or t - max(self.ended_at, self._settle_from) > settle:
                self.status, self.done_at = "done", t
        return self.status

    def _begin_closing(self, t: float, res: Any) -> None:
        """A primitive that ran out of its budget short of the goal (held off by an obstacle's
        potential, say) closes the gap on a minimum-jerk line the arm can follow, not in
        one jump."""
        T_end = Pose(res.position, res.quaternion).as_matrix()
        dp, da = pose_error(T_end, self._target)
        if dp <= POSITION_TOLERANCE and da <= ANGLE_TOLERANCE:
            return
        duration = self.timing.line_duration(T_end, self._target) if self.timing is not None else CLOSING_S
        q0 = Pose.from_matrix(T_end).quaternion
        self._closing = (t, T_end, q0, duration)

    def _closing_pose(self, t: float) -> np.ndarray:
        goal_T = self._target
        if self._closing is None:
            return goal_T
        t0, T0, q0, duration = self._closing
        s = min_jerk((t - t0) / duration)
        q1 = pose_of(goal_T, q0).quaternion  # the goal may still move: close on where it is now
        return Pose((1 - s) * T0[:3, 3] + s * goal_T[:3, 3], slerp(q0, q1, s)).as_matrix()


def min_jerk(u: float) -> float:
    """Minimum-jerk time law s(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


class LineExecutor(_Base):
    """Straight line (position) and slerp (orientation) on a minimum-jerk law, to a goal
    transform given or computed (callable) at the first tick; it lasts ``duration`` (s) or,
    with ``duration=None``, what the ``timing`` (ArmTiming) allows for that line."""

    def __init__(
        self,
        arm: Any,
        goal: np.ndarray | Callable[[], np.ndarray],
        duration: float | None,
        label: str,
        timing: Any = None,
        follow: bool = False,
    ) -> None:
        super().__init__(arm, label)
        if duration is None and timing is None:
            raise InputError(f"{label}: a line needs a duration or a timing to choose one.")
        self.goal, self.duration, self.timing = goal, None if duration is None else float(duration), timing
        #: with ``follow``, a callable goal's position is read again every cycle (an online
        #: correction moves it slowly, rate-limited); the orientation stays the first one's
        self.follow = bool(follow) and callable(goal)
        self.T1: np.ndarray | None = None  # the goal, from the first tick (its position followed with ``follow``)
        #: (t0, T0, q0, q1, duration) of the line, set at the first tick
        self._line: tuple[float, np.ndarray, np.ndarray, np.ndarray, float] | None = None

    def _goal(self) -> np.ndarray:
        return self.goal() if callable(self.goal) else self.goal

    def predicted_path(self, start: np.ndarray | None = None) -> np.ndarray:
        """Tool-tip positions (n, 3) still to come (world frame), from ``start`` (3,) when the
        line has not begun and another motion comes first (default the measured tip)."""
        if self.status != "running":
            return (self.T1 if self.T1 is not None else self._goal())[:3, 3][None].copy()
        if self.commanded is not None:
            p0 = self.commanded[:3, 3]
        elif self.start_T is not None:
            p0 = self.start_T[:3, 3]
        else:
            p0 = self.arm.measured_pose().position if start is None else np.asarray(start, float)
        p1 = (self.T1 if self.T1 is not None else self._goal())[:3, 3]
        s = np.linspace(0.0, 1.0, PATH_SAMPLES)[:, None]
        return (1 - s) * p0[None] + s * p1[None]

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        if self._line is None:
            self.t0 = t
            T0, T1 = self.commanded_start(), self._goal()
            duration = self.duration if self.duration is not None else self.timing.line_duration(T0, T1)
            self.duration, self.T1 = duration, T1
            q0 = Pose.from_matrix(T0).quaternion
            self._line = (t, T0, q0, pose_of(T1, q0).quaternion, duration)
        elif self.T1 is None:  # set with the line at the first tick
            raise RuntimeError(f"{self.label}: the line has no goal.")
        elif self.follow:  # one goal call per cycle: an online correction moves it at a bounded rate
            self.T1 = np.array(self.T1, float)
            self.T1[:3, 3] = self._goal()[:3, 3]
        t0, T0, q0, q1, duration = self._line
        T1 = self.T1
        s = min_jerk((t - t0 + dt) / duration)
        p = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
        q = slerp(q0, q1, s)
        if not self._servo(Pose(p, q).as_matrix()):
            return self.status
        if t - t0 + dt >= duration:
            dp, _ = pose_error(self.arm.measured_pose().as_matrix(), T1)
            if dp < 3 * POSITION_TOLERANCE or t - t0 > duration + SETTLE_BUDGET:
                self.status = "done"
        return self.status

    def commanded_start(self) -> np.ndarray:
        return self.start_pose().as_matrix()


class JawExecutor(_Base):
    """Open or close the jaw; done when the measured angle has stopped moving (or the budget),
    or, opening with ``until`` (rad), once the jaw is at least that open (it keeps opening)."""

    moves = False  # the tool tip stays where it is

    def __init__(self, arm: Any, close: bool, label: str, budget: float = 0.6, until: float | None = None) -> None:
        super().__init__(arm, label)
        self.close, self.budget, self.until = close, budget, until
        self._last: float | None = None
        self._still = 0

    def predicted_path(self) -> np.ndarray:
        """The tool tip does not move: its measured position (1, 3)."""
        return self.arm.measured_pose().position[None].copy()

    def tick(self, t: float, dt: float) -> str:
        if self.status != "running":
            return self.status
        if self.t0 is None:
            self.t0 = t
            (self.arm.close_jaw if self.close else self.arm.open_jaw)()
        a = self.arm.jaw_angle()
        if self.until is not None and not self.close and a >= self.until:
            self.status = "done"
            return self.status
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
        #: a sequence counts as a motion (its jaw parts hold the tip where its motions leave it)
        self.moves = True
        self.i = 0
        self.status = "running"
        self.failure = ""

    def start_from(self, T: np.ndarray) -> None:
        """Take over a moving arm (:meth:`_Base.start_from`): the first part starts from ``T``
        when it moves the tool; a jaw first holds the last command, so the arm comes to rest."""
        if self.i == 0 and self.parts[0].moves:
            self.parts[0].start_from(T)

    @property
    def current(self) -> Any:
        return self.parts[min(self.i, len(self.parts) - 1)]

    @property
    def arm(self) -> Any:
        """The arm the current part drives."""
        return self.current.arm

    def predicted_path(self) -> np.ndarray:
        """Tool-tip positions (n, 3) still to come: the current part's, then the lines' goals."""
        paths = [self.current.predicted_path()]
        for part in self.parts[self.i + 1 :]:
            paths.append(
                part.predicted_path(paths[-1][-1]) if isinstance(part, LineExecutor) else part.predicted_path()
            )
        return np.concatenate(paths, axis=0)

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

    def measured_pose(self) -> Pose:
        return self._arm.measured_pose()

    def servo_pose(self, pose: Pose) -> None:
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


__all__ = [
    "Executor",
    "JawExecutor",
    "LineExecutor",
    "MotionExecutor",
    "Sequence",
    "TrackedArm",
    "min_jerk",
    "pose_error",
    "pose_of",
]

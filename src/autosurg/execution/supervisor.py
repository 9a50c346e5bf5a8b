"""The supervisor: sense, plan, execute with situation awareness, recover from failures.

One episode (:meth:`Supervisor.run`):

1. sense until the scene is at rest (camera frames through perception, arm kinematics);
2. plan with the ASP task planner from the sensed facts (one :class:`TaskPlanner` per episode,
   so re-plans reuse its grounding);
3. execute the plan step by step; the actions of a step (one per arm in parallel mode) run
   together, each as an executor servoing its arm every control cycle; SA is updated and the
   action's failure checks run every control cycle, camera frames every ``sense_period``;
4. on a failure: stop every motion (hold the measured pose), re-sense until at rest, re-plan
   (at most ``max_replans`` times); when no plan exists, stop safely and say why;
5. when a plan is done, re-sense and plan again: an empty plan means the goal holds.

The supervisor reaches the robot only through :mod:`autosurg.interfaces` (arms) and a sensor
(:mod:`.sensing`); time advances through a clock (``step()`` one control cycle, ``time``,
``dt``). Ground truth never enters its decisions; observers (safety monitor, fault log) may
watch each cycle from outside.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from autosurg.awareness import (
    ArmReading, Failure, Situation, check_carry, check_grasp, check_move_peg, check_move_ring, check_placement,
    extraction_target, grasp_target, grasp_transform, handover_targets, opposite_grasp, peg_target, ring_on_peg,
)
from autosurg.awareness.situation import GRASP_REACH, HOLD_ANGLE
from autosurg.world import ARMS, InputError, other_arm
from autosurg.world.scenario import MODES

from .executors import JawExecutor, LineExecutor, MotionExecutor, Sequence
from .log import EpisodeLog

#: Lift of a released tool before it returns home (m) and the durations of both (s).
RETREAT_LIFT = 0.015
RETREAT_LIFT_S, RETREAT_HOME_S = 0.4, 1.0
#: Extraction lift duration (s).
EXTRACT_S = 1.2
#: Downsampling of the recorded trajectories (control cycles).
RECORD_EVERY = 2


@dataclass(frozen=True)
class SupervisorConfig:
    """Episode parameters.

    Attributes
    ----------
    mode : "sequential" or "parallel" (one action per arm per step)
    optimize : closest ring first among shortest plans
    sense_period : seconds between camera frames while acting
    max_replans : re-plans after failures before giving up
    time_budget : simulated seconds for the whole episode
    plan_timeout : seconds per planning call
    step_budget : simulated seconds per plan step
    settle_max : longest wait for the scene to come to rest when re-sensing (s)
    """

    mode: str = "sequential"
    optimize: bool = False
    sense_period: float = 0.2
    max_replans: int = 8
    time_budget: float = 400.0
    plan_timeout: float = 30.0
    step_budget: float = 12.0
    settle_max: float = 2.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}.")
        if not self.sense_period > 0 or self.max_replans < 0 or not self.time_budget > 0:
            raise InputError("sense_period and time_budget must be positive and max_replans >= 0.")


@dataclass
class ActionRecord:
    """One executed action for the timeline."""

    plan: int
    step: int
    arm: str
    atom: str
    t0: float
    t1: float = math.nan
    status: str = "running"
    why: str = ""
    helper: bool = False  # the free arm's approach during move(A,center)

    def to_json(self) -> dict:
        return {"plan": self.plan, "step": self.step, "arm": self.arm, "atom": self.atom, "t0": round(self.t0, 4),
                "t1": round(self.t1, 4), "status": self.status, "why": self.why, "helper": self.helper}


@dataclass
class Outcome:
    """What an episode did (the supervisor's view; ground truth is judged by the caller)."""

    success: bool
    reason: str
    task_time: float
    plans: list[dict] = field(default_factory=list)
    failures: list[dict] = field(default_factory=list)
    recoveries: list[dict] = field(default_factory=list)
    actions: list[ActionRecord] = field(default_factory=list)
    snapshots: list[tuple[float, str, np.ndarray]] = field(default_factory=list)
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    cycle_s: list[float] = field(default_factory=list)
    servo_s: list[float] = field(default_factory=list)
    cycles: int = 0
    frames: int = 0
    dropped_frames: int = 0


class _TrackedArm:
    """An interfaces.Arm proxy that remembers the jaw command and times the servo calls."""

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


class _Run:
    """An action in progress: its executors, its per-cycle check, its check at the end."""

    def __init__(self, action: Any, executors: list, check: Callable[[], Failure | None] | None = None,
                 finish: Callable[[], Failure | None] | None = None, helper_arm: str | None = None) -> None:
        self.action, self.executors, self.check, self.finish, self.helper_arm = action, executors, check, finish, helper_arm


class Supervisor:
    """Runs one episode.

    Parameters
    ----------
    arms : arm name -> interfaces.Arm
    clock : object with ``step()`` (one control cycle), ``time`` (s) and ``dt`` (s)
    sensor : :class:`.sensing.CameraSensor` or :class:`.sensing.OracleSensor`
    planner : reasoning.TaskPlanner
    library : motion.GestureLibrary (move_ring, move_peg, move_center)
    arm_sides : arm -> "left" / "right"
    config : SupervisorConfig
    log : EpisodeLog
    reach : optional arm -> callable(T_world_tip) -> bool (kinematic reach check)
    fallback_pegs : peg positions used for pegs perception did not find
    obstacles : callable(pegs dict, excluded names) -> list of obstacles for the DMPs
    observers : callables ``f(supervisor)`` run every control cycle (safety, fault log)
    """

    def __init__(self, arms: dict[str, Any], clock: Any, sensor: Any, planner: Any, library: Any,
                 arm_sides: dict[str, str], config: SupervisorConfig, log: EpisodeLog,
                 reach: dict[str, Callable[[np.ndarray], bool]] | None = None,
                 fallback_pegs: dict[str, tuple[float, float]] | None = None,
                 obstacles: Callable[[dict, set], list] | None = None,
                 observers: tuple = ()) -> None:
        self.arms = {a: _TrackedArm(arm) for a, arm in arms.items()}
        self.clock, self.sensor, self.planner, self.config, self.log = clock, sensor, planner, config, log
        self.arm_sides = dict(arm_sides)
        self.reach = reach or {}
        self.fallback_pegs = dict(fallback_pegs or {})
        self.obstacles = obstacles
        self.observers = tuple(observers)
        # one primitive per arm and gesture: both arms may run the same gesture at once
        self.dmps = {a: {g: copy.deepcopy(library[g]) for g in library.names()} for a in ARMS}
        self.sa: Situation | None = None
        self.out = Outcome(False, "", 0.0)
        self.plan_version = 0
        self._next_sense = 0.0
        self._traj: dict[str, list] = {"t": []}
        for a in ARMS:
            self._traj[f"{a}_measured"] = []
            self._traj[f"{a}_commanded"] = []
        self.homes: dict[str, np.ndarray] = {}

    # ================================================================== episode
    def run(self) -> Outcome:
        """Run the episode to the goal, to a safe stop, or to the time budget."""
        cfg = self.config
        t_start = self.clock.time
        for a, arm in self.arms.items():
            self.homes[a] = arm.measured_pose().as_matrix()
        self._measure()
        self._initial_sense()
        self._snapshot("initial scene")
        replans, plans = 0, 0
        while True:
            plans += 1
            facts = self.sa.facts()
            self.log.write("sense", self.clock.time, facts=facts.to_atoms(), situation=self.sa.describe(),
                           sensor=self.sensor.last_status)
            result = self.planner.plan(facts, cfg.mode, cfg.optimize, cfg.plan_timeout)
            self.plan_version += 1
            plan_doc = {"version": self.plan_version, "t": round(self.clock.time, 4), "status": result.status,
                        "horizon": result.horizon, "optimal": result.optimal,
                        "actions": [a.to_json() for a in result.actions], "explanation": list(result.explanation),
                        "facts": facts.to_atoms(), "planning_s": round(result.times.get("total_s", math.nan), 4)}
            self.out.plans.append(plan_doc)
            self.log.write("plan", self.clock.time, **{k: v for k, v in plan_doc.items() if k != "t"})
            if result.status != "plan":
                why = " ".join(result.explanation[-2:]) or result.status
                return self._finish(False, f"no plan from the sensed facts ({result.status}): {why}", t_start)
            if not result.actions:
                return self._finish(True, "every ring in view is on the peg of its colour", t_start)
            if plans > cfg.max_replans + 4:
                return self._finish(False, f"gave up after {plans - 1} plans without reaching the goal", t_start)
            failure = self._execute(result)
            if failure is None:
                self._sense_until_settled()
                continue
            replans += 1
            self.out.failures.append(failure.to_json() | {"plan": self.plan_version})
            self.log.write("failure", self.clock.time, plan=self.plan_version, **failure.to_json())
            self._stop_motion()
            self._snapshot(f"failure: {failure.message}")
            if failure.kind == "time_budget":
                return self._finish(False, failure.message, t_start)
            if replans > cfg.max_replans:
                return self._finish(False, f"stopped after {cfg.max_replans} re-plans; last failure: {failure.message}", t_start)
            opened = self._open_empty_jaws()
            self._sense_until_settled()
            did = "stopped the motion, " + (f"opened the empty jaw of {', '.join(opened)}, " if opened else "")
            rec = {"t": round(self.clock.time, 4), "after": failure.kind, "action": failure.action,
                   "did": did + "re-sensed until the scene was at rest, re-planned", "new_plan": self.plan_version + 1}
            self.out.recoveries.append(rec)
            self.log.write("recovery", self.clock.time, **{k: v for k, v in rec.items() if k != "t"})

    def _finish(self, success: bool, reason: str, t_start: float) -> Outcome:
        self._stop_motion()
        self._snapshot("end of the episode")
        out = self.out
        out.success, out.reason, out.task_time = success, reason, self.clock.time - t_start
        out.frames, out.dropped_frames = self.sensor.frames, self.sensor.dropped
        out.trajectory = {k: np.asarray(v) for k, v in self._traj.items()}
        self.log.write("supervisor_end", self.clock.time, success=success, reason=reason, task_time_s=round(out.task_time, 4),
                       plans=len(out.plans), failures=len(out.failures), frames=out.frames, cycles=out.cycles)
        return out

    # ================================================================== sensing
    def _measure(self) -> None:
        t = self.clock.time
        for a, arm in self.arms.items():
            reading = ArmReading(a, arm.measured_pose().as_matrix(), arm.jaw_angle(), arm.jaw_closed)
            if self.sa is not None:
                self.sa.update_arm(reading, t)
            else:
                self._pending_readings = getattr(self, "_pending_readings", {})
                self._pending_readings[a] = reading

    def _sense(self) -> bool:
        t = self.clock.time
        sightings = self.sensor.sense(t)
        self._next_sense = t + self.config.sense_period
        if sightings is None:
            return False
        if self.sa is None:
            pegs = dict(self.fallback_pegs)
            pegs.update(self.sensor.pegs())
            self.sa = Situation(pegs, self.arm_sides, self.reach)
            for r in getattr(self, "_pending_readings", {}).values():
                self.sa.update_arm(r, t)
        for ring in self.sa.update_rings(sightings, t):
            self.log.write("observation", t, message=f"the {ring} ring is seen away from the jaws that held it.")
        return True

    def _initial_sense(self) -> None:
        # the first usable frame also finds the base plane and the pegs
        deadline = self.clock.time + 5.0
        while self.sa is None and self.clock.time < deadline:
            if not self._sense():
                self._cycle_idle(int(round(0.05 / self.clock.dt)))
        if self.sa is None:
            raise InputError("the camera delivered no usable frame in 5 s.")
        self._sense_until_settled()
        for a, arm in self.arms.items():  # a scenario may start with a ring in hand
            r = self.sa.arms[a]
            if arm.jaw_closed and r.jaw >= HOLD_ANGLE:
                from autosurg.awareness import core_circle_distance

                best = min(self.sa.rings.values(), default=None,
                           key=lambda s: core_circle_distance(r.tip[:3, 3], s.centre, s.normal))
                if best is not None and core_circle_distance(r.tip[:3, 3], best.centre, best.normal) < GRASP_REACH:
                    self.sa.mark_grasp(a, best.colour)

    def _sense_until_settled(self) -> None:
        """Sense every 0.1 s until two consecutive frames agree within 0.5 mm for every ring and
        no ring seen before is missing, or ``settle_max`` s."""
        t_end = self.clock.time + self.config.settle_max
        prev: dict[str, np.ndarray] | None = None
        frames = 0
        while True:
            if self._sense():
                frames += 1
                now = {c: s.centre.copy() for c, s in self.sa.rings.items() if self.sa.visible(c)}
                missing = [c for c in self.sa.rings if not self.sa.visible(c) and self.sa.holder(c) is None]
                if prev is not None and frames >= 2 and not missing and set(now) == set(prev) and all(
                        np.linalg.norm(now[c] - prev[c]) < 5e-4 for c in now):
                    return
                prev = now
            if self.clock.time >= t_end:
                return
            self._cycle_idle(int(round(0.1 / self.clock.dt)))

    def _cycle_idle(self, n: int) -> None:
        for _ in range(max(1, n)):
            self.clock.step()
            self._measure()
            self._record()
            for obs in self.observers:
                obs(self)

    def _snapshot(self, label: str) -> None:
        rgb = self.sensor.snapshot()
        if rgb is not None:
            self.out.snapshots.append((round(self.clock.time, 3), label, rgb.copy()))

    def _record(self) -> None:
        self.out.cycles += 1
        if self.out.cycles % RECORD_EVERY:
            return
        self._traj["t"].append(self.clock.time)
        for a, arm in self.arms.items():
            self._traj[f"{a}_measured"].append(self.sa.arms[a].tip[:3, 3].copy() if self.sa else np.full(3, np.nan))
            cmd = arm.last_command
            self._traj[f"{a}_commanded"].append(cmd[:3, 3].copy() if cmd is not None else np.full(3, np.nan))

    def _open_empty_jaws(self) -> list[str]:
        """Open every jaw commanded closed that holds nothing (closed on air after a missed
        grasp or a slip): harmless, and it spares the plan a release."""
        opened = []
        for a, arm in self.arms.items():
            if arm.jaw_closed and a not in self.sa.held:
                ex = JawExecutor(arm, False, f"open {a}")
                while ex.tick(self.clock.time, self.clock.dt) == "running":
                    self._cycle_idle(1)
                opened.append(a)
        self._measure()
        return opened

    def _stop_motion(self) -> None:
        for a, arm in self.arms.items():
            try:
                arm.servo_pose(arm.measured_pose())
            except InputError:
                pass

    # ================================================================== acting
    def _execute(self, result: Any) -> Failure | None:
        steps: dict[int, list] = {}
        for act in result.actions:
            steps.setdefault(act.step, []).append(act)
        why = {}
        for line in result.explanation:
            if line.startswith("step "):
                why[line.split(":", 1)[1].split(";")[0].strip()] = line
        t_episode_end = self.clock.time + self.config.time_budget
        for step in sorted(steps):
            runs = []
            for act in steps[step]:
                run = self._make_run(act)
                if isinstance(run, Failure):
                    return run
                runs.append(run)
                rec = ActionRecord(self.plan_version, step, act.arm, act.atom, self.clock.time, why=why.get(act.atom, ""))
                run.record = rec
                self.out.actions.append(rec)
                self.log.write("action_start", self.clock.time, plan=self.plan_version, step=step, arm=act.arm,
                               atom=act.atom, why=rec.why)
                if run.helper_arm:
                    run.helper_record = ActionRecord(self.plan_version, step, run.helper_arm,
                                                     f"approach ring at hand-over ({act.atom})", self.clock.time, helper=True)
                    self.out.actions.append(run.helper_record)
            failure = self._run_step(runs, self.clock.time + self.config.step_budget, t_episode_end)
            for run in runs:
                status = "failed" if failure is not None and failure.action == run.action.atom else (
                    "stopped" if failure is not None else "done")
                for rec in (run.record, getattr(run, "helper_record", None)):
                    if rec is not None:
                        rec.t1, rec.status = self.clock.time, status
                self.log.write("action_end", self.clock.time, plan=self.plan_version, step=step, arm=run.action.arm,
                               atom=run.action.atom, status=status)
            if failure is not None:
                return failure
        return None

    def _run_step(self, runs: list[_Run], deadline: float, t_episode_end: float) -> Failure | None:
        dt = self.clock.dt
        finished: set[int] = set()
        while True:
            self.clock.step()
            c0 = time.perf_counter()
            servo0 = sum(a.servo_time for a in self.arms.values())
            sensor0 = self.sensor.time_s  # capture + perception, excluded from the cycle cost
            self._measure()
            t = self.clock.time
            if t >= self._next_sense:
                self._sense()
            failure = None
            for i, run in enumerate(runs):
                if i in finished:
                    continue
                states = [ex.tick(t, dt) for ex in run.executors]
                bad = next((ex for ex in run.executors if ex.status == "failed"), None)
                if bad is not None:
                    failure = Failure("motion_refused", run.action.atom, bad.failure, t)
                elif run.check is not None:
                    failure = run.check()
                if failure is None and all(s == "done" for s in states):
                    finished.add(i)
                    if run.finish is not None:
                        failure = run.finish()
                if failure is not None:
                    break
            sense_s = self.sensor.time_s - sensor0
            self.out.cycle_s.append(time.perf_counter() - c0 - sense_s - (sum(a.servo_time for a in self.arms.values()) - servo0))
            self.out.servo_s.append(sum(a.servo_time for a in self.arms.values()) - servo0)
            self._record()
            for obs in self.observers:
                obs(self)
            if failure is not None:
                return failure
            if len(finished) == len(runs):
                return None
            if t > deadline:
                return Failure("timeout", runs[0].action.atom, f"step did not finish within {self.config.step_budget:.0f} s.", t)
            if t > t_episode_end:
                return Failure("time_budget", runs[0].action.atom, f"the episode exceeded its {self.config.time_budget:.0f} s budget.", t)

    # ------------------------------------------------------------------ action -> executors
    def _obstacles(self, exclude: set) -> list:
        if self.obstacles is None:
            return []
        return self.obstacles(self.sa.pegs, exclude)

    def _make_run(self, act: Any) -> _Run | Failure:
        sa, arm_name, kind, args = self.sa, act.arm, act.kind, act.args
        arm = self.arms[arm_name]
        t = self.clock.time
        if kind == "move_ring":
            ring = args[2]
            return self._move_ring(act, arm_name, ring)
        if kind == "grasp":
            ring = args[2]
            giver = sa.holder(ring)

            def finish() -> Failure | None:
                self._measure()
                if giver is not None and giver != arm_name:
                    r = sa.arms[arm_name]
                    held = r.jaw_closed and r.jaw >= HOLD_ANGLE
                    if held:
                        sa.hand_over(giver, arm_name)
                else:
                    held = sa.mark_grasp(arm_name, ring)
                return check_grasp(sa, act.atom, arm_name, ring, held)

            return _Run(act, [JawExecutor(arm, True, act.atom)], finish=finish)
        if kind == "extract":
            ring = args[2]
            if sa.held.get(arm_name) != ring:
                return Failure("ring_fallen", act.atom, f"{arm_name} does not hold the {ring} ring.", t)
            T_tip_ring = sa.T_tip_ring[arm_name]
            ex = LineExecutor(arm, lambda: extraction_target(sa.arms[arm_name].tip, T_tip_ring), EXTRACT_S, act.atom)
            return _Run(act, [ex], check=lambda: check_carry(sa, act.atom, arm_name, ring))
        if kind == "move_peg":
            peg = args[2]
            ring = sa.held.get(arm_name)
            if ring is None:
                return Failure("ring_fallen", act.atom, f"{arm_name} holds no ring to place.", t)
            goal = peg_target(sa.pegs[peg], sa.arms[arm_name].tip, sa.T_tip_ring[arm_name])
            ex = MotionExecutor(arm, self.dmps[arm_name]["move_peg"], lambda: goal, self._obstacles({peg}), act.atom)
            return _Run(act, [ex], check=lambda: check_move_peg(sa, act.atom, arm_name, ring, peg))
        if kind == "move_center":
            return self._move_center(act, arm_name)
        if kind == "release":
            return self._release(act, arm_name)
        return Failure("unknown_action", act.atom, f"no executor for action {act.atom}.", t)

    def _move_ring(self, act: Any, arm_name: str, ring: str) -> _Run | Failure:
        sa = self.sa
        T_ring = sa.ring_transform(ring)
        if T_ring is None:
            return Failure("ring_not_retrieved", act.atom, f"the {ring} ring is not in view.", self.clock.time)
        s = sa.rings.get(ring)
        pts = s.points if s is not None else None
        chosen = grasp_target(T_ring[:3, 3], T_ring[:3, 2], sa.pegs, pts, self.reach.get(arm_name))
        if chosen is None:
            return Failure("ring_unreachable", act.atom, f"no grasp of the {ring} ring is within {arm_name}'s joint limits.", self.clock.time)
        state = {"angle": chosen[1], "centre": T_ring[:3, 3].copy(), "T": chosen[0]}

        def goal() -> np.ndarray:
            # follow the ring online: same grasp angle on the ring's new pose; choose again
            # when that grasp falls out of reach
            Tr = sa.ring_transform(ring)
            if Tr is None or np.linalg.norm(Tr[:3, 3] - state["centre"]) < 2e-4:
                return state["T"]
            state["centre"] = Tr[:3, 3].copy()
            T = grasp_transform(Tr[:3, 3], Tr[:3, 2], state["angle"])
            check = self.reach.get(arm_name)
            if check is not None and not check(T):
                s2 = sa.rings.get(ring)
                again = grasp_target(Tr[:3, 3], Tr[:3, 2], sa.pegs, s2.points if s2 else None, check)
                if again is not None:
                    T, state["angle"] = again
            state["T"] = T
            return T

        on = ring_on_peg(T_ring[:3, 3], sa.pegs)
        ex = MotionExecutor(self.arms[arm_name], self.dmps[arm_name]["move_ring"], goal,
                            self._obstacles({on} if on else set()), act.atom)
        self.log.write("target", self.clock.time, atom=act.atom, grasp_angle_deg=round(math.degrees(chosen[1]), 1),
                       grasp_point_mm=[round(float(v) * 1000, 2) for v in chosen[0][:3, 3]])
        return _Run(act, [ex], check=lambda: check_move_ring(sa, act.atom, arm_name, ring, planned_peg=on))

    def _move_center(self, act: Any, main: str) -> _Run | Failure:
        sa = self.sa
        ring = sa.held.get(main)
        if ring is None:
            return Failure("ring_fallen", act.atom, f"{main} holds no ring to bring to the centre.", self.clock.time)
        free = other_arm(main)
        T_main, T_free, _ = handover_targets(self.arm_sides[main], sa.arms[main].tip, sa.T_tip_ring[main])
        ex_main = MotionExecutor(self.arms[main], self.dmps[main]["move_center"], lambda: T_main, self._obstacles(set()), act.atom)
        state = {"T": T_free}

        def free_goal() -> np.ndarray:
            # once the ring has arrived, grasp where it is seen, opposite the main arm's jaws
            if ex_main.status == "done" or ex_main.ended_at is not None:
                s = sa.rings.get(ring)
                if s is not None and sa.visible(ring) and s.time >= (ex_main.ended_at or 0.0):
                    state["T"] = opposite_grasp(s.transform(), sa.arms[main].tip)
            return state["T"]

        ex_free = MotionExecutor(self.arms[free], self.dmps[free]["move_ring"], free_goal, self._obstacles(set()),
                                 f"{free} to the hand-over")
        return _Run(act, [ex_main, ex_free], check=lambda: check_carry(sa, act.atom, main, ring), helper_arm=free)

    def _release(self, act: Any, arm_name: str) -> _Run:
        sa = self.sa
        arm = self.arms[arm_name]
        ring = sa.held.get(arm_name)
        placing = None
        if ring is not None and sa.holder(ring) == arm_name and len([a for a, r in sa.held.items() if r == ring]) == 1:
            T_ring = sa.predicted_ring(arm_name)
            near = min(sa.pegs, key=lambda p: math.hypot(T_ring[0, 3] - sa.pegs[p][0], T_ring[1, 3] - sa.pegs[p][1]))
            if math.hypot(T_ring[0, 3] - sa.pegs[near][0], T_ring[1, 3] - sa.pegs[near][1]) < 0.004:
                placing = near

        def lift() -> np.ndarray:
            T = sa.arms[arm_name].tip.copy()
            T[2, 3] += RETREAT_LIFT
            return T

        parts = [JawExecutor(arm, False, act.atom), LineExecutor(arm, lift, RETREAT_LIFT_S, f"{arm_name} lifts"),
                 LineExecutor(arm, self.homes[arm_name], RETREAT_HOME_S, f"{arm_name} returns home")]
        seq = Sequence(parts, on_done={0: lambda: sa.mark_release(arm_name)})

        def finish() -> Failure | None:
            if placing is None:
                return None
            for _ in range(5):  # a fresh frame of the settled ring (frames may be dropped)
                if self._sense():
                    break
                self._cycle_idle(int(round(0.05 / self.clock.dt)))
            return check_placement(sa, act.atom, ring, placing)

        return _Run(act, [seq], finish=finish)


__all__ = ["ActionRecord", "Outcome", "Supervisor", "SupervisorConfig"]

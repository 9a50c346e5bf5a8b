"""The supervisor: sense, plan, execute with situation awareness, recover from failures.

One episode (:meth:`Supervisor.run`):

0. with a ``startup`` (the calibration at start, :mod:`.start_calibration`): run it on the
   raw arms, under the time budget and the observers, and command the arms it returns (the
   corrected ones) from then on; the task time starts after it;
1. sense until the scene is at rest (camera frames through perception, arm kinematics);
   a jaw commanded closed and measured at the hold angle holds something: the ring seen
   at its tip, or, when none fits (the parked pose after the calibration at start is out
   of the camera's view), the arm shows its jaw to the camera and looks again, and failing
   that lowers it to the board and lets go, so the ring is seen where it lies
   (:meth:`Supervisor.reveal_holds`);
2. plan with the ASP task planner from the sensed facts (one :class:`TaskPlanner` per episode,
   so re-plans reuse its grounding);
3. execute the plan (:mod:`.scheduler`): each action starts when the actions it depends on
   are done (:mod:`.schedule`: in sequential mode the one before it), as executors servoing
   its arm(s) every control cycle (:mod:`.actions`), its motions timed as fast as the arm's
   limits allow (:mod:`.timing`); a released arm returns home in the background, clear of
   the other arm; SA is updated and the action's failure checks run every control cycle,
   camera frames every ``sense_period`` and when an action needs one; each action is
   stamped when it ends;
4. on a failure: stop every motion (hold the measured pose), re-sense until at rest, re-plan
   (at most ``max_replans`` times); when no plan exists, stop safely and say why;
5. when a plan is done, re-sense and plan again: an empty plan means the goal holds for
   the rings in view, and it is verified against what the arms sense: while a jaw holds
   something the situation cannot name, the goal is not declared (the hold is revealed as
   in 1, then the supervisor plans again; still unnamed, the episode ends unsuccessful,
   ``unverified_goal``).

Whatever happens, :meth:`Supervisor.run` returns an :class:`Outcome` with a reason: a
runtime failure (:class:`.errors.RunFailure`: no usable camera frame, inconsistent sensed
facts, the episode's time budget, checked at every control cycle) ends the episode as not
successful, after stopping the arms.

The supervisor reaches the robot only through :mod:`autosurg.interfaces` (arms) and a sensor
(:mod:`.sensing`); time advances through a clock (``step()`` one control cycle, ``time``,
``dt``). Ground truth never enters its decisions; observers (safety monitor, fault log) may
watch each cycle from outside.
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections.abc import Callable
from collections.abc import Set as AbstractSet
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.awareness import ArmReading, Situation, core_circle_distance, ring_on_peg
from autosurg.awareness.situation import FOLLOW_TOLERANCE, GRASP_REACH, HOLD_ANGLE
from autosurg.world import ARMS, InconsistentFactsError, InputError
from autosurg.world.scene import PEG_HEIGHT, RING_MAJOR_RADIUS

from .actions import ActionBuilder, ActionRun
from .corrections import GraspMemory, OffsetMeasurement, instrument_offset
from .errors import BudgetExceeded, RunFailure
from .executors import JawExecutor, TrackedArm
from .frames import annotate_frame
from .log import EpisodeLog
from .records import ActionRecord, ActionRecorder, Outcome, SupervisorConfig
from .scene_watch import SceneChange
from .scheduler import PlanRun, Retreats

if TYPE_CHECKING:  # the sensors import perception: the supervisor needs only their protocol
    from .sensing import Sensor

#: Downsampling of the recorded trajectories (control cycles).
RECORD_EVERY = 2
#: Longest wait for the first usable camera frame (s).
FIRST_FRAME_WAIT = 5.0
#: Two consecutive frames agree (the scene is at rest) when every ring's centre moved less
#: than this (m): 4 sigma of the norm of the 3-D difference of two frames' centres of a ring
#: at rest in ``harsh`` (per-axis jitter up to 0.22 mm measured; see
#: :mod:`autosurg.awareness.failures` for the table); was 0.5 mm, which ``harsh`` frames fail.
SETTLE_AGREEMENT = 0.001
#: A jaw commanded closed and measured at the hold angle holds something. A ring seen off
#: the pegs with its centre within this of the tool tip is taken to be it (m): a held ring's
#: centre lies R from the tip, and the jaws hide part of it, which biases the torus fit's
#: centre by a few mm (7 mm measured at ``dvrk`` before the calibration at start), hence R +
#: FOLLOW_TOLERANCE rather than the core-circle test of a grasp (GRASP_REACH).
HELD_MATCH = RING_MAJOR_RADIUS + FOLLOW_TOLERANCE
#: Where an arm shows the camera what its jaw holds (m, x by the arm's side): above its half
#: of the board on the line between the pegs (35 mm from the nearest), in the camera's view
#: (the parked pose after the calibration at start is not), a hanging ring (<= 2R + 2r =
#: 17 mm below the tip) above the peg tops.
SHOW_POINT = (0.045, 0.0, PEG_HEIGHT + 0.02)
#: Tool-tip height (m) at which an arm lets go of what it holds and perception cannot name:
#: a ring hanging below the tip is then a few mm above the board.
DROP_HEIGHT = 0.02
#: Rounds of showing (then dropping) an unidentified hold, or of looking for a ring seen
#: before, before the goal is refused.
REVEAL_ROUNDS = 2
#: With no ring in view at all, the supervisor watches this long (s) before refusing the goal:
#: longer than a view blocked for a moment (the fault mix occludes up to 2 s).
NO_RING_WAIT_S = 3.0
#: An arm whose tool stands this close (horizontally, m) to where a missing ring was last
#: seen may hide it (the parked shaft is vertical over its tip; its stereo shadow is a few
#: cm wide at the board): it moves clear before the supervisor looks again.
LOOK_CLEAR = 0.04


class Supervisor:
    """Runs one episode.

    Parameters
    ----------
    arms : arm name -> interfaces.Arm
    clock : object with ``step()`` (one control cycle), ``time`` (s) and ``dt`` (s)
    sensor : :class:`.sensing.CameraSensor` or :class:`.sensing.OracleSensor`
    planner : reasoning.TaskPlanner
    library : motion.GestureLibrary (move_ring, move_peg, move_center)
    arm_sides : arm -> "left" / "right" (the reachability regions)
    config : SupervisorConfig
    log : EpisodeLog
    reach : optional arm -> callable(T_world_tip) -> bool (inverse kinematics within the limits)
    layout_pegs : the task's peg layout (name -> (x, y)). Never a source of facts: a peg
        perception did not find is reported and left out of the facts. Only used, for
        safety, to keep the motion clear of where such a peg may stand.
    obstacles : callable(pegs dict, excluded names, names kept with a small margin) -> list
        of obstacles for the DMPs
    observers : callables ``f(supervisor)`` run every control cycle (safety, fault log)
    timing : optional arm -> :class:`.timing.ArmTiming`; an arm without one runs its gestures
        at the demonstrations' learned durations and its lines at fixed durations
    startup : optional ``startup(arms, clock) -> arms or None`` run before the first frame
        (the calibration at start): it gets the raw arms and a clock whose every cycle runs
        the observers and checks the time budget; the arms it returns (corrected ones)
        replace them. A :class:`.errors.RunFailure` it raises ends the episode. Its
        simulated time counts in the time budget, not in the task time (``Outcome.startup_s``).
    grasp_clear : optional arm -> ``clear(T_world_tip, pegs) -> bool``: the arm's instrument
        (shaft, wrist) keeps clear of the pegs at that grasp pose; among the grasps of a ring
        the best-scoring clear one is taken, the best reachable one when none is clear
    shaft_axes : optional arm -> callable(T_world_tip believed) -> (wrist point (3,), shaft
        direction (3,) away from the wrist), from the arm's nominal kinematics: where the arm
        believes its shaft is, to compare with the shaft the camera sees
        (:mod:`.corrections`); without it the tool is not looked for in the cloud
    """

    def __init__(
        self,
        arms: dict[str, Any],
        clock: Any,
        sensor: Sensor,
        planner: Any,
        library: Any,
        arm_sides: dict[str, str],
        config: SupervisorConfig,
        log: EpisodeLog,
        reach: dict[str, Callable[[np.ndarray], bool]] | None = None,
        layout_pegs: dict[str, tuple[float, float]] | None = None,
        obstacles: Callable[[dict[str, tuple[float, float]], AbstractSet[str], AbstractSet[str]], list] | None = None,
        observers: tuple = (),
        timing: dict[str, Any] | None = None,
        startup: Callable[[dict[str, Any], Any], dict[str, Any] | None] | None = None,
        grasp_clear: dict[str, Callable[[np.ndarray, dict], bool]] | None = None,
        shaft_axes: dict[str, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]] | None = None,
    ) -> None:
        self.raw_arms = dict(arms)
        self.arms = {a: TrackedArm(arm) for a, arm in arms.items()}
        self.startup = startup
        self.grasp_clear = dict(grasp_clear or {})
        self.starting_up = False  # during the start-up phase (observers may tell it apart)
        self.clock, self.sensor, self.planner, self.config, self.log = clock, sensor, planner, config, log
        self.arm_sides = dict(arm_sides)
        self.reach = dict(reach or {})
        self.layout_pegs = dict(layout_pegs or {})
        self.obstacles = obstacles
        self.observers = tuple(observers)
        self.timing = dict(timing or {})
        self.shaft_axes = dict(shaft_axes or {})
        #: Optional :class:`.control.SupervisorControl` (a person's pause, abort, approval,
        #: step, fault injection), checked every cycle, at each plan and before each action.
        self.control: Any = None
        #: Grasp attempts per ring and tool offsets per arm seen by the camera (:mod:`.corrections`).
        self.grasps = GraspMemory()
        # one primitive per arm and gesture: both arms may run the same gesture at once
        self.dmps = {a: {g: copy.deepcopy(library[g]) for g in library.names()} for a in ARMS}
        self.sa: Situation | None = None
        self.out = Outcome(False, "", 0.0)
        #: The actions' records in ``out.actions`` and the log: started, under way, ended.
        self.recorder = ActionRecorder(self.out, log)
        self.plan_version = 0
        self.homes: dict[str, np.ndarray] = {}
        self._builder = ActionBuilder(self)
        self.retreats = Retreats(self)
        self._next_sense = 0.0
        self._last_frame = -math.inf
        self._pending_readings: dict[str, ArmReading] = {}
        self._t_start = 0.0
        self._deadline = math.inf
        self._traj: dict[str, list] = {"t": []}
        for a in ARMS:
            self._traj[f"{a}_measured"] = []
            self._traj[f"{a}_commanded"] = []

    @property
    def situation(self) -> Situation:
        """The situation awareness, made from the first usable camera frame: every step of
        the episode after the initial sensing (which ends the episode when no frame comes)
        has it, so its absence is a programming error, not a runtime failure."""
        if self.sa is None:
            raise RuntimeError("the supervisor has no situation before its first usable camera frame.")
        return self.sa

    # ================================================================== episode
    def run(self) -> Outcome:
        """Run the episode to the goal, to a safe stop, to the time budget or to a runtime
        failure; the Outcome says which (``stop``) and why (``reason``)."""
        self._t_start = self.out.t_start = self.clock.time
        self._deadline = self._t_start + self.config.time_budget
        try:
            if self.startup is not None:
                self.starting_up = True
                try:
                    arms = self.startup(dict(self.raw_arms), _ObservedClock(self))
                finally:
                    self.starting_up = False
                if arms is not None:
                    self.arms = {a: TrackedArm(arm) for a, arm in arms.items()}
                    # reachability is the commanded arm's: a corrected arm's offsets move
                    # poses near a joint limit out of reach of its commands
                    for a, arm in arms.items():
                        if a in self.reach and callable(getattr(arm, "reachable", None)):
                            self.reach[a] = arm.reachable
                # the task starts now; the budget still counts from the start
                self.out.startup_s = self.clock.time - self._t_start
                self._t_start = self.out.t_start = self.clock.time
            return self._episode()
        except RunFailure as exc:
            return self._abort(exc)

    def _episode(self) -> Outcome:
        cfg = self.config
        for a, arm in self.arms.items():
            self.homes[a] = arm.measured_pose().as_matrix()
        self.measure()
        self._initial_sense()
        self._look_for_pegs()
        self._snapshot("initial scene")
        replans, plans, reveals, looks = 0, 0, 0, 0
        why_plan = "the first plan, from the initial scene"
        if self.unidentified_holds():
            self.reveal_holds(self.unidentified_holds())
        while True:
            plans += 1
            facts = self._facts()
            self.log.write(
                "sense",
                self.clock.time,
                facts=facts.to_atoms(),
                situation=self.situation.describe(),
                sensor=self.sensor.last_status,
            )
            result = self.planner.plan(facts, cfg.mode, cfg.optimize, cfg.plan_timeout)
            self.plan_version += 1
            plan_doc = {
                "version": self.plan_version,
                "t": round(self.clock.time, 4),
                "status": result.status,
                "horizon": result.horizon,
                "optimal": result.optimal,
                "actions": [a.to_json() for a in result.actions],
                "explanation": list(result.explanation),
                "facts": facts.to_atoms(),
                "planning_s": round(result.times.get("total_s", math.nan), 4),
                "reason": why_plan,
            }
            self.out.plans.append(plan_doc)
            self.log.write("plan", self.clock.time, **{k: v for k, v in plan_doc.items() if k != "t"})
            self._check_budget()  # planning takes the clock's time on a real robot
            if self.control is not None:
                self.control.review_plan(self, plan_doc)
            if result.status != "plan":
                why = " ".join(result.explanation[-2:]) or result.status
                return self._finish(False, f"no plan from the sensed facts ({result.status}): {why}", "no_plan")
            if not result.actions:
                # the goal is verified against what the jaws sense: a jaw that holds
                # something the situation cannot name is not an empty hand
                unnamed = self.unidentified_holds()
                if unnamed and reveals < REVEAL_ROUNDS:
                    reveals += 1
                    self.reveal_holds(unnamed)
                    why_plan = (
                        f"the goal looked reached, but the jaw of {', '.join(unnamed)} holds something no ring "
                        f"was named for; it was shown to the camera and the scene is planned again"
                    )
                    continue
                if unnamed:
                    return self._finish(
                        False,
                        f"the jaw of {', '.join(unnamed)} holds something perception does not "
                        f"see, after showing it to the camera and releasing it",
                        "unverified_goal",
                    )
                # a ring seen before and not in view now has not been seen on its peg: it may
                # lie under a parked instrument (its shaft and the stereo shadow hide it)
                missing = self.missing_rings()
                if missing and looks < REVEAL_ROUNDS:
                    looks += 1
                    self.look_for(missing, home=looks == REVEAL_ROUNDS)
                    why_plan = (
                        f"the goal looked reached, but the {', '.join(missing)} ring seen before was not in view; "
                        f"the arms moved clear of where it was and the scene is planned again"
                    )
                    continue
                # no ring in view at all is no evidence of a finished task (a scenario has
                # rings): look once with every arm out of the view, then refuse the goal
                if not self.situation.rings and looks < REVEAL_ROUNDS:
                    looks = REVEAL_ROUNDS
                    self.look_for([], home=True)
                    self._wait_for_a_ring(NO_RING_WAIT_S)
                    why_plan = (
                        "no ring was in view; every arm went back to its start pose, the supervisor watched "
                        f"for up to {NO_RING_WAIT_S:.0f} s and the scene is planned again"
                    )
                    continue
                if not self.situation.rings:
                    return self._finish(
                        False,
                        "the goal cannot be verified: no ring is in view, even with every arm back at its start pose",
                        "unverified_goal",
                    )
                if missing:
                    where = "; ".join(
                        f"the {c} ring, last seen at {np.round(self.situation.rings[c].centre[:2] * 1000, 1).tolist()} mm "
                        f"{self.situation.unseen_for(c):.1f} s ago"
                        for c in missing
                    )
                    return self._finish(
                        False,
                        f"the goal cannot be verified: {where}, is not in view, even with the "
                        f"arms moved clear of where it was",
                        "unverified_goal",
                    )
                # the planner's goal covers the rings an arm reaches (the paper's); one in view
                # that no arm reaches and is not on its peg is still not done
                stray = [c for c in self.situation.known_rings() if self.situation.ring_peg(c) != c]
                if stray:
                    return self._finish(
                        False,
                        f"the rings the arms reach are on their pegs, but the {', '.join(stray)} "
                        f"ring (in view, reached by no arm) is not on the peg of its colour",
                        "unreachable_rings",
                    )
                return self._finish(True, "every ring in view is on the peg of its colour", "goal")
            if plans > cfg.max_replans + 4:
                return self._finish(False, f"gave up after {plans - 1} plans without reaching the goal", "plan_limit")
            failure = PlanRun(self, result, facts.to_atoms()).run()
            if isinstance(failure, SceneChange):
                self._snapshot(f"scene change: {failure.message}")
                self._sense_until_settled()
                why_plan = f"re-plan while acting: {failure.message}; {failure.decision}"
                continue
            if failure is None:
                self._sense_until_settled()
                why_plan = f"plan {self.plan_version} ran to its end; the scene re-sensed at rest is planned again"
                continue
            replans += 1
            self._record_failure(failure.to_json())
            self._stop_motion()
            self._snapshot(f"failure: {failure.message}")
            if replans > cfg.max_replans:
                n = cfg.max_replans
                why = f"stopped after {n} re-plan{'' if n == 1 else 's'}; last failure: {failure.message}"
                return self._finish(False, why, "replans_exhausted")
            why_plan = f"re-plan after {failure.kind} in {failure.action}: {failure.message.rstrip('.')}"
            opened = self._open_empty_jaws()
            self._sense_until_settled()
            if failure.kind == "grasp_failed":
                self._builder.after_failed_grasp(failure)
            elif failure.kind == "motion_refused":
                self._builder.after_refused_motion(failure)
            did = "stopped the motion, " + (f"opened the empty jaw of {', '.join(opened)}, " if opened else "")
            rec = {
                "t": round(self.clock.time, 4),
                "after": failure.kind,
                "action": failure.action,
                "did": did + "re-sensed until the scene was at rest, re-planned",
                "new_plan": self.plan_version + 1,
            }
            self.out.recoveries.append(rec)
            self.log.write("recovery", self.clock.time, **{k: v for k, v in rec.items() if k != "t"})

    def _record_failure(self, failure: dict) -> None:
        self.out.failures.append(failure | {"plan": self.plan_version})
        self.log.write("failure", self.clock.time, plan=self.plan_version, **failure)

    def _abort(self, exc: RunFailure) -> Outcome:
        """A runtime failure: close the actions under way, record it, stop."""
        t = self.clock.time
        under_way = self.recorder.under_way
        action = under_way[0].atom if under_way else ""
        for rec in under_way:
            self.close_action(rec, "stopped")
        self._record_failure({"kind": exc.kind, "action": action, "message": exc.message, "time": round(t, 4)})
        return self._finish(False, exc.message.rstrip("."), exc.stop)

    def _finish(self, success: bool, reason: str, stop: str) -> Outcome:
        self._stop_motion("the episode ended")
        self._snapshot("end of the episode")
        out = self.out
        out.success, out.reason, out.stop, out.task_time = success, reason, stop, self.clock.time - self._t_start
        out.frames, out.dropped_frames = self.sensor.frames, self.sensor.dropped
        out.trajectory = {k: np.asarray(v) for k, v in self._traj.items()}
        self.log.write(
            "supervisor_end",
            self.clock.time,
            success=success,
            stop=stop,
            reason=reason,
            task_time_s=round(out.task_time, 4),
            plans=len(out.plans),
            failures=len(out.failures),
            frames=out.frames,
            cycles=out.cycles,
        )
        return out

    def _check_budget(self) -> None:
        if self.clock.time > self._deadline:
            raise BudgetExceeded(self.config.time_budget)

    def _advance(self) -> None:
        """One control cycle of the clock; every loop that waits goes through here."""
        if self.control is not None:
            self.control.cycle(self)
        self.clock.step()
        self._check_budget()

    # ================================================================== sensing
    def measure(self) -> None:
        """Read both arms into the situation (kept until the situation exists)."""
        t = self.clock.time
        for a, arm in self.arms.items():
            reading = ArmReading(a, arm.measured_pose().as_matrix(), arm.jaw_angle(), arm.jaw_closed)
            if self.sa is not None:
                self.sa.update_arm(reading, t)
            else:
                self._pending_readings[a] = reading

    def request_frame(self, t: float) -> None:
        """Sense at the first control cycle at or after ``t``, and no sooner than
        ``frame_interval`` after the last frame (the camera's frame rate)."""
        self._next_sense = min(self._next_sense, max(t, self._last_frame + self.config.frame_interval))

    def obstacles_except(self, exclude: AbstractSet[str], tight: AbstractSet[str] = frozenset()) -> list:
        """DMP obstacles: the pegs perception found and, for safety, where the layout puts a
        peg it did not find; ``exclude`` left out (the target peg of a placement), ``tight``
        kept with a small margin (the peg a ring to grasp sits on: the grasp point is
        beside it, and the approach must not cross its top)."""
        if self.obstacles is None:
            return []
        return self.obstacles(self.safety_pegs(), exclude, tight)

    def safety_pegs(self) -> dict[str, tuple[float, float]]:
        """Where a peg may stand, for the motion's and the grasp's geometry (never for facts):
        the pegs perception found and, for a peg it did not find, where the layout puts it
        (a ring threaded on an unseen grey peg is still grasped beside that peg)."""
        pegs = {p: xy for p, xy in self.layout_pegs.items() if p in self.situation.pegs_not_seen}
        pegs.update(self.situation.pegs)
        return pegs

    def see_tool(self, arm: str, since: float) -> OffsetMeasurement | None:
        """The arm's tool offset seen in the last camera frame, if that frame was taken at or
        after ``since`` and the shaft was found in it (None otherwise)."""
        cloud = self.sensor.last_cloud
        axis = self.shaft_axes.get(arm)
        if cloud is None or axis is None or cloud[2] < since or arm not in self.situation.arms:
            return None
        try:
            wrist, up = axis(self.situation.arms[arm].tip)
            others = tuple(
                self.shaft_axes[a](self.situation.arms[a].tip)
                for a in self.shaft_axes
                if a != arm and a in self.situation.arms
            )
        except InputError:
            return None
        return instrument_offset(cloud[0], cloud[1], wrist, up, self.situation.pegs, others)

    def _sense(self) -> bool:
        t = self.clock.time
        sightings = self.sensor.sense(t)
        self._next_sense = t + self.config.sense_period
        self._last_frame = t
        if sightings is None:
            return False
        sa = self.sa
        if sa is None:
            sa = self.sa = Situation(self.sensor.pegs(), self.arm_sides, self.reach, expected_pegs=self.layout_pegs)
            for r in self._pending_readings.values():
                sa.update_arm(r, t)
            if sa.pegs_not_seen:
                missing = ", ".join(sa.pegs_not_seen)
                self.log.write(
                    "observation",
                    t,
                    pegs_not_seen=sa.pegs_not_seen,
                    message=f"perception did not find the peg(s) {missing}; no fact names them, so the "
                    f"planner treats them as unavailable (the motion still keeps clear of where "
                    f"the layout puts them).",
                )
        for ring in sa.update_rings(sightings, t):
            self.log.write("observation", t, message=f"the {ring} ring is seen away from the jaws that held it.")
        return True

    def _initial_sense(self) -> None:
        # the first usable frame also finds the base plane and the pegs
        deadline = self.clock.time + FIRST_FRAME_WAIT
        while not self._sense():
            if self.clock.time >= deadline:
                s = self.sensor
                raise RunFailure(
                    "no_frame",
                    f"the camera delivered no usable frame in {FIRST_FRAME_WAIT:g} s "
                    f"({s.dropped} dropped, {s.refused} refused by perception; last: "
                    f"{s.last_status or 'none'}).",
                )
            self._cycle_idle(int(round(0.05 / self.clock.dt)))
        self._sense_until_settled()
        for a in self.unidentified_holds():  # a scenario may start with a ring in hand
            self._identify_hold(a)

    # ================================================================== holds not seen
    def unidentified_holds(self) -> list[str]:
        """Arms whose jaw, commanded closed, is measured at the hold angle (something is
        between the jaws) while the situation names no ring they hold."""
        out = []
        for a, arm in self.arms.items():
            r = self.situation.arms.get(a)
            if r is not None and arm.jaw_closed and r.jaw >= HOLD_ANGLE and a not in self.situation.held:
                out.append(a)
        return out

    def _identify_hold(self, a: str) -> str | None:
        """The ring ``a``'s closed jaw holds, from the last frame: the one whose core circle
        passes within GRASP_REACH of the tip, else the nearest seen off the pegs with its
        centre within :data:`HELD_MATCH` of the tip; recorded as held (None: none fits)."""
        tip = self.situation.arms[a].tip[:3, 3]
        taken = set(self.situation.held.values())
        seen = [s for c, s in self.situation.rings.items() if self.situation.visible(c) and c not in taken]
        best = min(seen, default=None, key=lambda s: core_circle_distance(tip, s.centre, s.normal))
        if best is not None and core_circle_distance(tip, best.centre, best.normal) < GRASP_REACH:
            self.situation.mark_grasp(a, best.colour)
            return best.colour
        off = [s for s in seen if ring_on_peg(s.centre, self.situation.pegs) is None]
        best = min(off, default=None, key=lambda s: float(np.linalg.norm(s.centre - tip)))
        if best is None or np.linalg.norm(best.centre - tip) > HELD_MATCH:
            return None
        self.situation.mark_hold(a, best.colour)
        return best.colour

    def _run_executor(self, ex: Any) -> bool:
        """Tick one executor to its end, every cycle a control cycle; True when done."""
        while ex.tick(self.clock.time, self.clock.dt) == "running":
            self._cycle_idle(1)
        self.measure()
        return ex.status == "done"

    def _line(self, a: str, T: np.ndarray, label: str) -> bool:
        """Move ``a``'s tool on a line to ``T`` (4, 4) when its kinematics reach it."""
        from .executors import LineExecutor

        check = self.reach.get(a)
        if check is not None and not check(T):
            return False
        timing = self.timing.get(a)
        return self._run_executor(
            LineExecutor(self.arms[a], T, None if timing is not None else 1.0, label, timing=timing)
        )

    def reveal_holds(self, arms: list[str]) -> list[str]:
        """Make what each of ``arms``' closed jaws holds known (the goal is never declared
        while a jaw holds something unnamed): show it to the camera at :data:`SHOW_POINT`
        and look; if no ring fits, lower it over a clear spot of the board, open the jaw
        (the ring falls the last few mm and is seen where it lies) and go back home.
        Returns the arms still holding something unnamed; every step is logged."""
        left = []
        for a in arms:
            if a not in self.unidentified_holds():
                continue
            sign = -1.0 if self.arm_sides.get(a) == "left" else 1.0
            T = self._show_pose(a)
            jaw_deg = round(math.degrees(self.situation.arms[a].jaw), 1)
            shown = self._line(a, T, f"{a} shows its jaw to the camera")
            self._sense_until_settled()
            ring = self._identify_hold(a)
            if ring is not None:
                self.log.write(
                    "observation",
                    self.clock.time,
                    arm=a,
                    ring=ring,
                    jaw_deg=jaw_deg,
                    message=f"{a}'s closed jaw ({jaw_deg} deg) held something no ring seen matched; "
                    f"{'shown to the camera, ' if shown else ''}it is the {ring} ring.",
                )
                continue
            T[:3, 3] = self._drop_point(sign, T[:3, 3]) if shown else T[:3, 3]
            T[2, 3] = DROP_HEIGHT
            lowered = self._line(a, T, f"{a} lowers what it holds to the board")
            from .executors import JawExecutor

            self._run_executor(JawExecutor(self.arms[a], False, f"open {a}"))
            self.situation.mark_release(a)
            if a in self.homes:
                up = T.copy()
                up[2, 3] += 0.02
                self._line(a, up, f"{a} lifts")
                self._line(a, self.homes[a], f"{a} returns home")
            self._sense_until_settled()
            still = a in self.unidentified_holds()
            self.log.write(
                "observation",
                self.clock.time,
                arm=a,
                jaw_deg=jaw_deg,
                lowered=lowered,
                message=f"{a}'s closed jaw ({jaw_deg} deg) held something perception could not name "
                f"{'even when shown to the camera' if shown else '(it could not be shown)'}; "
                f"it was {'lowered to the board and ' if lowered else ''}released, to be seen "
                f"where it lies.",
            )
            if still:
                left.append(a)
        return left

    def missing_rings(self) -> list[str]:
        """Rings seen before that nobody holds and the last frame did not retrieve."""
        return [c for c in self.situation.rings if not self.situation.visible(c) and self.situation.holder(c) is None]

    def _wait_for_a_ring(self, budget: float) -> None:
        """Sense every 0.1 s until some ring is seen, at most ``budget`` s (a view blocked for
        a moment, by a hand or smoke, clears again)."""
        t_end = self.clock.time + budget
        while not self.situation.rings and self.clock.time < t_end:
            self._cycle_idle(int(round(0.1 / self.clock.dt)))
            self._sense()

    def _show_pose(self, a: str) -> np.ndarray:
        """``a``'s tool pose (4, 4) at its :data:`SHOW_POINT` (x by the arm's side), its
        orientation as it stands."""
        sign = -1.0 if self.arm_sides.get(a) == "left" else 1.0
        T = self.situation.arms[a].tip.copy()
        T[:3, 3] = (sign * SHOW_POINT[0], SHOW_POINT[1], SHOW_POINT[2])
        return T

    def _look_for_pegs(self) -> None:
        """When the first frame missed pegs of the layout (an instrument in front of one at its
        start pose), the arms that hold nothing move to their :data:`SHOW_POINT` and the next
        frame is searched for them again; logged, found or not."""
        sa, seek = self.situation, getattr(self.sensor, "seek_missing_pegs", None)
        if not sa.pegs_not_seen or seek is None:
            return
        missing = list(sa.pegs_not_seen)
        moved = []
        for a in self.arms:
            if a in sa.held:
                continue
            if self._line(
                a, self._show_pose(a), f"{a} moves clear so that the camera looks for the peg(s) {', '.join(missing)}"
            ):
                moved.append(a)
        if not moved:
            return
        seek()
        deadline = self.clock.time + FIRST_FRAME_WAIT
        while not self._sense() and self.clock.time < deadline:
            self._cycle_idle(int(round(0.05 / self.clock.dt)))
        added = sa.add_pegs(self.sensor.pegs())
        still = ", ".join(sa.pegs_not_seen) or "none"
        self.log.write(
            "observation",
            self.clock.time,
            pegs_found=added,
            pegs_not_seen=list(sa.pegs_not_seen),
            arms_moved=moved,
            message=f"with {', '.join(moved)} moved clear, perception looked again for the peg(s) "
            f"{', '.join(missing)}: found {', '.join(added) or 'none'}; still not seen: {still}.",
        )

    def look_for(self, rings: list[str], home: bool = False) -> None:
        """Move every arm whose tool stands within :data:`LOOK_CLEAR` (horizontally) of where
        one of ``rings`` was last seen to its :data:`SHOW_POINT`, clear of it, and sense
        until the scene is at rest; logged. With ``home`` (the last round) every arm that holds
        nothing goes back to where it stood when the task started instead: out of the camera's
        view after the calibration at start. (An arm at its show point can still hide a ring
        with its shaft, which leans from the tip towards the remote centre: seen with a ring on
        the grey3 peg under PSM2's shaft.)"""
        moved = []
        for a in self.arms:
            tip = self.situation.arms[a].tip[:3, 3]
            if a in self.situation.held:
                continue
            if home and a in self.homes:
                if self._line(a, self.homes[a], f"{a} goes back to its start pose to clear the camera's view"):
                    moved.append(a)
                continue
            if not any(np.hypot(*(tip[:2] - self.situation.rings[c].centre[:2])) < LOOK_CLEAR for c in rings):
                continue
            if self._line(a, self._show_pose(a), f"{a} moves clear of where the {', '.join(rings)} ring was seen"):
                moved.append(a)
        self._sense_until_settled()
        found = [c for c in rings if self.situation.visible(c)] if rings else self.situation.known_rings()
        what = f"the {', '.join(rings)} ring(s) seen before were not in view" if rings else "no ring was in view"
        self.log.write(
            "observation",
            self.clock.time,
            rings=list(rings),
            moved=moved,
            found=found,
            message=f"before declaring the goal: {what}; "
            f"{'moved ' + ', '.join(moved) + ' clear and ' if moved else ''}looked again: "
            f"{'found ' + ', '.join(found) if found else 'not found'}.",
        )

    def _drop_point(self, sign: float, near: np.ndarray) -> np.ndarray:
        """A board point (3,) on the arm's side, near ``near`` (3,), farthest from the pegs
        and the rings seen (a released ring lands clear of them)."""
        others = [np.array(xy, float) for xy in self.situation.pegs.values()]
        others += [s.centre[:2] for c, s in self.situation.rings.items() if self.situation.visible(c)]
        best, best_d = np.asarray(near, float), -1.0
        for dx in (-0.015, 0.0, 0.015):
            for dy in (-0.015, 0.0, 0.015):
                p = np.array([near[0] + dx, near[1] + dy])
                d = min((float(np.linalg.norm(p - o)) for o in others), default=1.0)
                if d > best_d:
                    best, best_d = np.array([p[0], p[1], near[2]]), d
        return best

    def _facts(self) -> Any:
        """The situation's facts; facts that cannot all hold (two rings seen on one peg) are
        sensed again once, then end the episode."""
        try:
            return self.situation.facts()
        except InconsistentFactsError as exc:
            self.log.write(
                "observation", self.clock.time, message=f"the sensed facts cannot all hold ({exc}); sensing again."
            )
        self._sense_until_settled()
        try:
            return self.situation.facts()
        except InconsistentFactsError as exc:
            raise RunFailure(
                "inconsistent_facts", f"the sensed facts cannot all hold after sensing again: {exc}"
            ) from None

    def _sense_until_settled(self) -> None:
        """Sense every 0.1 s until two consecutive frames agree within :data:`SETTLE_AGREEMENT` for every ring and
        no ring seen before is missing, or ``settle_max`` s."""
        t_end = self.clock.time + self.config.settle_max
        prev: dict[str, np.ndarray] | None = None
        frames = 0
        while True:
            if self._sense():
                frames += 1
                now = {c: s.centre.copy() for c, s in self.situation.rings.items() if self.situation.visible(c)}
                missing = [
                    c
                    for c in self.situation.rings
                    if not self.situation.visible(c) and self.situation.holder(c) is None
                ]
                if (
                    prev is not None
                    and frames >= 2
                    and not missing
                    and set(now) == set(prev)
                    and all(np.linalg.norm(now[c] - prev[c]) < SETTLE_AGREEMENT for c in now)
                ):
                    return
                prev = now
            if self.clock.time >= t_end:
                return
            self._cycle_idle(int(round(0.1 / self.clock.dt)))

    def _cycle_idle(self, n: int) -> None:
        for _ in range(max(1, n)):
            self._advance()
            self.measure()
            self.retreats.tick(self.clock.time, self.clock.dt)
            self._record()
            for obs in self.observers:
                obs(self)

    def _snapshot(self, label: str) -> None:
        rgb = self.sensor.snapshot()
        if rgb is None:
            return
        t = round(self.clock.time, 3)
        camera = self.sensor.camera
        if camera is not None and self.sa is not None:
            # what the supervisor believed at this moment, drawn where perception put it
            rgb = annotate_frame(rgb, camera.intrinsics.matrix(), camera.T_world_camera, self.sa.rings, t, label)
        self.out.snapshots.append((t, label, rgb.copy()))

    def _record(self) -> None:
        self.out.cycles += 1
        if self.out.cycles % RECORD_EVERY:
            return
        self._traj["t"].append(self.clock.time)
        sa = self.sa
        for a, arm in self.arms.items():
            self._traj[f"{a}_measured"].append(sa.arms[a].tip[:3, 3].copy() if sa is not None else np.full(3, np.nan))
            cmd = arm.last_command
            self._traj[f"{a}_commanded"].append(cmd[:3, 3].copy() if cmd is not None else np.full(3, np.nan))

    def _open_empty_jaws(self) -> list[str]:
        """Open every jaw commanded closed that holds nothing (closed on air after a missed
        grasp or a slip): harmless, and it spares the plan a release."""
        opened = []
        for a, arm in self.arms.items():
            if arm.jaw_closed and a not in self.situation.held:
                ex = JawExecutor(arm, False, f"open {a}")
                while ex.tick(self.clock.time, self.clock.dt) == "running":
                    self._cycle_idle(1)
                opened.append(a)
        self.measure()
        return opened

    def _stop_motion(self, why: str = "the supervisor stopped every motion") -> None:
        self.retreats.cancel_all(why)
        for arm in self.arms.values():
            with contextlib.suppress(InputError):  # the measured pose refused (at a limit): nothing safer to command
                arm.servo_pose(arm.measured_pose())

    # ================================================================== acting
    def open_action(self, act: Any, step: int) -> ActionRecord:
        """Record and log planned action ``act``'s start now (ended by :meth:`close_action`)."""
        return self.recorder.start(act, self.plan_version, step, self.clock.time)

    def start_action(self, run: ActionRun, step: int) -> tuple[ActionRecord, ActionRecord | None]:
        """A planned action starts now (the console is told first): its record and, at a
        hand-over, the free arm's (None otherwise), both to end with :meth:`close_action`."""
        if self.control is not None:
            self.control.action_starting(self, run)
        act, t = run.action, self.clock.time
        record = self.open_action(act, step)
        helper = None
        if run.helper is not None:
            helper = self.recorder.start_helper(self.plan_version, step, run.helper.arm.name, act.atom, t)
        return record, helper

    def close_action(self, rec: ActionRecord | None, status: str) -> None:
        """Stamp an action's end now (when it ended, not when its step did) and log it; a
        record already ended (or None) is left as it is."""
        self.recorder.end(rec, status, self.clock.time)


class _ObservedClock:
    """The supervisor's clock for a start-up phase: each ``step()`` is one control cycle that
    checks the time budget and runs the observers (safety is measured then too)."""

    def __init__(self, sup: Supervisor) -> None:
        self._sup = sup
        self.dt = sup.clock.dt

    @property
    def time(self) -> float:
        return self._sup.clock.time

    def step(self) -> None:
        self._sup._advance()
        for obs in self._sup.observers:
            obs(self._sup)


__all__ = ["ActionRecord", "Outcome", "Supervisor", "SupervisorConfig"]

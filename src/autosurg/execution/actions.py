"""Planned actions turned into running executors, with their situation-awareness checks.

:class:`ActionBuilder` makes an :class:`ActionRun` per planned action: the executors that
drive the arm(s) (:mod:`.executors`), a check run every control cycle and a check run when
the executors are done (some wait for a camera frame taken after the motion ended, e.g. to
see where a released ring settled). An action that cannot start (the ring it needs is not
held, no grasp is reachable) gives a :class:`autosurg.awareness.Failure` instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.awareness import (
    Failure,
    check_carry,
    check_grasp,
    check_move_peg,
    check_move_ring,
    check_placement,
    extraction_target,
    grasp_target,
    grasp_transform,
    handover_targets,
    opposite_grasp,
    peg_target,
    ring_on_peg,
)
from autosurg.awareness.situation import HOLD_ANGLE
from autosurg.world import other_arm
from autosurg.world.scene import PEG_HEIGHT

from .corrections import (
    BOARD_LOWERING,
    MIN_ANGLE_CHANGE,
    MIN_COMMAND_CHANGE,
    ON_BOARD_HEIGHT,
    ONLINE_AGREEMENT,
    ONLINE_FRAMES,
    ONLINE_RANGE,
    ONLINE_RATE,
    ONLINE_STEP,
    GraspAttempt,
    bounded,
    choose_grasp,
    closed_on_nothing,
    command_difference,
    handover_turn,
    lowering_after,
    rate_limited,
    shifted,
)
from .executors import Executor, JawExecutor, LineExecutor, MotionExecutor, Sequence

if TYPE_CHECKING:  # the supervisor builds its actions here
    from .supervisor import Supervisor

#: Lift of a released tool before it returns home (m); with no timing, the durations of the
#: lift and of the return (s).
RETREAT_LIFT = 0.015
RETREAT_LIFT_S, RETREAT_HOME_S = 0.4, 1.0
#: A releasing jaw is clear of the ring's tube once this open (rad): the tips are then
#: 2 * 10.2 mm * sin(17.5 deg) = 6.1 mm apart around a 3 mm tube; the lift starts then.
RELEASE_CLEAR_ANGLE = math.radians(35.0)
#: Extraction lift duration with no timing (s).
EXTRACT_S = 1.2
#: Longest wait for a camera frame after a release over a peg (s) and the retry period (s).
FRAME_WAIT_S, FRAME_RETRY_S = 1.0, 0.05
#: Longest wait, once the ring reached the hand-over point, for a frame showing where it is
#: (s); without one the free arm grasps where the ring was meant to be.
HANDOVER_FRAME_WAIT_S = 0.3
#: The free arm of a hand-over waits this far back along its approach axis from its grasp
#: point until the ring is at the hand-over point (m), then descends to it on a line (lasting
#: HANDOVER_DESCENT_S without timing): the open jaws (40 deg, the tips 3.5 mm off the axis)
#: are then 13.5 mm above the tube's top, out of the path of the arriving ring.
HANDOVER_STANDOFF = 0.015
HANDOVER_DESCENT_S = 0.4
#: Duration of the descent beside a peg without timing (s).
DESCENT_S = 0.5
#: A peg whose axis is closer than this to a grasp point (below its top) is beside it (m):
#: peg radius + the obstacles' 4 mm margin + 4 mm, where that margin's potential still acts.
BESIDE_PEG = 0.010
#: A grasp beside a peg (a ring on it, or one it leans on) is approached from above: the
#: gesture ends this far above the peg's top, right over the grasp point, and the tool comes
#: down on a vertical line (m). The open jaws reach 3.9 mm sideways from the tip and lie
#: above it; coming down beside the peg on the gesture's curve, the inner jaw clipped the
#: peg's top edge. Straight down, the instrument keeps its clearance at the grasp pose
#: (0.8 mm) all the way; 6 mm covers the tracking and calibration errors (2 mm) and the
#: gesture's approach over the top.
ABOVE_PEG_CLEAR = 0.006
#: Turn a retried hand-over grasp to another point of the ring (:func:`.corrections.handover_turn`);
#: off: it made the free arm's joints jump (see :meth:`ActionBuilder._move_center`).
HANDOVER_TURN = False
#: A verdict that needs more evidence (a frame after the tool moved away).
UNDECIDED = "undecided"


def above_peg(T_grasp: np.ndarray, clear: float = ABOVE_PEG_CLEAR) -> np.ndarray:
    """The tool pose (4, 4) right above the grasp pose ``T_grasp`` (4, 4), same orientation,
    the tip ``clear`` (m) above the pegs' top (``T_grasp`` itself when that is lower)."""
    T = np.array(T_grasp, float)
    T[2, 3] = max(T[2, 3], PEG_HEIGHT + clear)
    return T


def approach_beside_peg(
    arm: Any, dmp: Any, goal: Callable[[], np.ndarray], obstacles: list, label: str, timing: Any = None
) -> Sequence:
    """The approach to a grasp beside a peg: the gesture to :func:`above_peg` of the goal,
    then straight down to the goal (a line following the goal's position, which an online
    correction may move). ``goal`` () -> (4, 4) tool pose; ``timing`` an ArmTiming or None
    (then the line lasts :data:`DESCENT_S`)."""
    ex_over = MotionExecutor(arm, dmp, lambda: above_peg(goal()), obstacles, label, timing=timing)
    ex_down = LineExecutor(
        arm,
        goal,
        None if timing is not None else DESCENT_S,
        f"{label}: down beside the peg",
        timing=timing,
        follow=True,
    )
    return Sequence([ex_over, ex_down])


def low_beside_peg(p: np.ndarray, pegs: dict[str, tuple[float, float]], clear: float = ABOVE_PEG_CLEAR) -> bool:
    """Is a tool tip at ``p`` (3,) below the pegs' top + ``clear`` and within
    :data:`BESIDE_PEG` of a peg's axis (its jaws or shaft beside the peg)?"""
    return p[2] < PEG_HEIGHT + clear - 1e-3 and any(
        math.hypot(p[0] - xy[0], p[1] - xy[1]) < BESIDE_PEG for xy in pegs.values()
    )


def leaving_peg(
    arm: Any, tip: np.ndarray, pegs: dict[str, tuple[float, float]], label: str, timing: Any, then: Any
) -> Any:
    """``then`` (an executor), preceded by a straight lift of the tool to :func:`above_peg`
    when it starts low beside a peg (``tip`` (4, 4), the measured tool pose): a gesture
    learned to start from above the board would otherwise sweep its jaws or shaft sideways
    into the peg (seen after a slip or a missed grasp beside a peg, the jaws left open there)."""
    if not low_beside_peg(tip[:3, 3], pegs):
        return then
    lift = LineExecutor(
        arm, above_peg(tip), None if timing is not None else DESCENT_S, f"{label}: up clear of the peg", timing=timing
    )
    return Sequence([lift, then])


def handover_standoff(T_grasp: np.ndarray, distance: float = HANDOVER_STANDOFF) -> np.ndarray:
    """The tool pose (4, 4) ``distance`` (m) back along the approach axis (tool z) from the
    grasp pose ``T_grasp`` (4, 4), same orientation."""
    T = np.array(T_grasp, float)
    T[:3, 3] -= distance * T[:3, 2]
    return T


@dataclass
class _HandoverGrasp:
    """Where the free arm of a hand-over grasps, T_world_tip (4, 4), and whether that is
    final (the ring seen since it arrived, or the wait for a frame over)."""

    T: np.ndarray
    final: bool = False


class ActionRun:
    """An action in progress.

    Parameters
    ----------
    action : reasoning.Action
    executors : executors ticked together every cycle (``tick(t, dt) -> status``)
    check : per-cycle failure check, or None
    finish : ``finish(final) -> Failure | None | UNDECIDED``, run once the executors are
        done (and, with ``needs_frame``, a frame taken after that was processed), or None;
        UNDECIDED (only when ``final`` is False) runs the ``retreat`` as part of the action
        and asks again, finally, from a frame taken after it
    helper : the free arm's executor of a hand-over (also in ``executors``), or None
    needs_frame : ``finish`` needs a camera frame taken after the executors ended
    retreat : callable() -> executor taking the arm home after the action (a release); the
        scheduler runs it in the background, unless the action needed it (``retreated``)
    """

    def __init__(
        self,
        action: Any,
        executors: list,
        check: Callable[[], Failure | None] | None = None,
        finish: Callable[[bool], Any] | None = None,
        helper: Any = None,
        needs_frame: bool = False,
        retreat: Callable[[], Any] | None = None,
    ) -> None:
        self.action, self.executors, self.check, self.finish = action, executors, check, finish
        self.helper, self.needs_frame, self.retreat = helper, needs_frame, retreat
        self.retreated = False
        self.done = False
        self.ended_at: float | None = None  # when the executors finished

    def tick(self, t: float, dt: float, sup: Supervisor) -> Failure | None:
        """One control cycle; sets ``done`` when the action has ended well."""
        if self.ended_at is None:
            states = [ex.tick(t, dt) for ex in self.executors]
            bad = next((ex for ex in self.executors if ex.status == "failed"), None)
            if bad is not None:
                return Failure("motion_refused", self.action.atom, bad.failure, t)
            failure = self.check() if self.check is not None else None
            if failure is not None or not all(s == "done" for s in states):
                return failure
            self.ended_at = t
            if self.needs_frame:
                sup.request_frame(t)
                return None
        elif self.needs_frame and sup.situation.frame_time <= self.ended_at:
            if t - self.ended_at < FRAME_WAIT_S:
                sup.request_frame(t + FRAME_RETRY_S)  # the last frame was dropped: try again soon
                return None
            # judging from a sighting older than the action would be judging the past
            return Failure(
                "unverified",
                self.action.atom,
                f"no camera frame in the {FRAME_WAIT_S:g} s after {self.action.atom} to check its outcome.",
                t,
            )
        retreat = self.retreat
        final = retreat is None or self.retreated
        verdict = self.finish(final) if self.finish is not None else None
        if verdict == UNDECIDED and retreat is not None and not self.retreated:
            # not seen where it should be yet (the tool may hide it, the ring may still slide):
            # go home first and look again
            self.executors, self.retreated, self.ended_at = [retreat()], True, None
            return None
        self.done = True
        return None if verdict == UNDECIDED else verdict


class OnlineCorrection:
    """The last centimetres of an approach to a ring: servo the tool offset the camera sees.

    Called with the target (where the true tip should go, (4, 4)) every cycle, returns the
    command: the target shifted by the attempt's applied offset. Within
    :data:`.corrections.ONLINE_RANGE` of it, frames are requested at the camera's rate; each
    sighting of the tool (:meth:`Supervisor.see_tool`) moves the applied offset towards the
    seen one (bounded), at most :data:`.corrections.ONLINE_RATE` fast, every cycle; it stops
    looking after two sightings that agree once the goal nearly caught up, or after
    :data:`.corrections.ONLINE_FRAMES` frames.
    """

    def __init__(self, sup: Supervisor, arm: str, attempt: GraspAttempt) -> None:
        self.sup, self.arm, self.attempt = sup, arm, attempt
        self.seen_t, self.settled, self.tries = -math.inf, False, 0
        self.wanted: np.ndarray | None = None  # the offset (3,) the last sighting asks for

    def __call__(self, T: np.ndarray) -> np.ndarray:
        sup, attempt = self.sup, self.attempt
        now = sup.clock.time
        if self.wanted is not None:  # one call per control cycle: the goal moves at ONLINE_RATE
            attempt.applied_offset = rate_limited(attempt.applied_offset, self.wanted, ONLINE_RATE * sup.clock.dt)
        cmd = shifted(T, attempt.applied_offset)
        if (
            not self.settled
            and self.tries < ONLINE_FRAMES
            and np.linalg.norm(sup.situation.arms[self.arm].tip[:3, 3] - cmd[:3, 3]) < ONLINE_RANGE
        ):
            sup.request_frame(now)
            if now > self.seen_t and sup.situation.frame_time >= now:
                self.tries += 1
                self.seen_t = now
                seen = sup.see_tool(self.arm, since=now)
                if seen is not None:
                    wanted = bounded(seen.offset)
                    # settled: two sightings agree and the goal has caught up (frames cost time)
                    self.settled = bool(
                        self.wanted is not None
                        and np.linalg.norm(wanted - self.wanted) < ONLINE_AGREEMENT
                        and np.linalg.norm(wanted - attempt.applied_offset) <= ONLINE_STEP
                    )
                    self.wanted = wanted
                    attempt.seen, attempt.frames = seen, attempt.frames + 1
                    sup.grasps.offsets[self.arm] = wanted
        attempt.command = cmd
        return cmd


class ActionBuilder:
    """Makes :class:`ActionRun` objects for a supervisor (its situation, arms, primitives,
    reach checks, obstacles, home poses and log)."""

    def __init__(self, sup: Supervisor) -> None:
        self.sup = sup
        #: arm -> the grasp attempt its last approach to a ring prepared (completed by the grasp)
        self.pending: dict[str, GraspAttempt] = {}

    def make(self, act: Any) -> ActionRun | Failure:
        """The run of a planned action, or the Failure that keeps it from starting."""
        sa, arm_name, kind, args = self.sup.situation, act.arm, act.kind, act.args
        t = self.sup.clock.time
        if kind == "move_ring":
            return self._move_ring(act, arm_name, args[2])
        if kind == "grasp":
            return self._grasp(act, arm_name, args[2])
        if kind == "extract":
            ring = args[2]
            if sa.held.get(arm_name) != ring:
                return Failure("ring_fallen", act.atom, f"{arm_name} does not hold the {ring} ring.", t)
            T_tip_ring = sa.T_tip_ring[arm_name]
            timing = self.sup.timing.get(arm_name)
            ex: Executor = LineExecutor(
                self.sup.arms[arm_name],
                lambda: extraction_target(sa.arms[arm_name].tip, T_tip_ring),
                None if timing is not None else EXTRACT_S,
                act.atom,
                timing=timing,
            )
            return ActionRun(act, [ex], check=lambda: check_carry(sa, act.atom, arm_name, ring))
        if kind == "move_peg":
            peg = args[2]
            ring = sa.held.get(arm_name)
            if ring is None:
                return Failure("ring_fallen", act.atom, f"{arm_name} holds no ring to place.", t)
            if peg not in sa.pegs:
                return Failure("peg_not_seen", act.atom, f"the {peg} peg was not found by perception.", t)
            goal = peg_target(
                sa.pegs[peg], sa.arms[arm_name].tip, sa.T_tip_ring[arm_name], reach=self.sup.reach.get(arm_name)
            )
            timing = self.sup.timing.get(arm_name)
            ex = MotionExecutor(
                self.sup.arms[arm_name],
                self.sup.dmps[arm_name]["move_peg"],
                lambda: goal,
                self.sup.obstacles_except({peg}),
                act.atom,
                timing=timing,
            )
            ex = leaving_peg(
                self.sup.arms[arm_name], sa.arms[arm_name].tip, self.sup.safety_pegs(), act.atom, timing, ex
            )
            return ActionRun(act, [ex], check=lambda: check_move_peg(sa, act.atom, arm_name, ring, peg))
        if kind == "move_center":
            return self._move_center(act, arm_name)
        if kind == "release":
            return self._release(act, arm_name)
        return Failure("unknown_action", act.atom, f"no executor for action {act.atom}.", t)

    def _grasp(self, act: Any, arm_name: str, ring: str) -> ActionRun:
        sup, sa = self.sup, self.sup.situation
        giver = sa.holder(ring)
        attempt = self.pending.pop(arm_name, None)
        if attempt is not None and attempt.ring != ring:
            attempt = None
        if attempt is not None:
            self._log_online(act.atom, attempt)

        def finish(final: bool) -> Failure | None:
            sup.measure()
            if giver is not None and giver != arm_name:
                r = sa.arms[arm_name]
                held = r.jaw_closed and r.jaw >= HOLD_ANGLE
                if held:
                    sa.hand_over(giver, arm_name)
                if attempt is not None and attempt.handover:
                    attempt.measured, attempt.jaw, attempt.held = r.tip.copy(), float(r.jaw), bool(held)
                    sup.grasps.add(attempt)
            else:
                held = sa.mark_grasp(arm_name, ring, tip_offset=None if attempt is None else attempt.applied_offset)
                if attempt is not None:  # the evidence a retry corrects from
                    r = sa.arms[arm_name]
                    attempt.measured, attempt.jaw, attempt.held = r.tip.copy(), float(r.jaw), bool(held)
                    sup.grasps.add(attempt)
            return check_grasp(sa, act.atom, arm_name, ring, held)

        return ActionRun(act, [JawExecutor(sup.arms[arm_name], True, act.atom)], finish=finish)

    def _write_correction(
        self, kind: str, atom: str, attempt: GraspAttempt, measured: dict, changed: dict, message: str
    ) -> None:
        """The log's ``correction`` record of a grasp attempt: ``kind`` (online, retry), what was
        measured, what changes, and the sentence for the reader."""
        self.sup.log.write(
            "correction",
            self.sup.clock.time,
            kind=kind,
            atom=atom,
            arm=attempt.arm,
            ring=attempt.ring,
            measured=measured,
            changed=changed,
            message=message,
        )

    def _log_online(self, atom: str, attempt: GraspAttempt) -> None:
        """The online correction of an approach that ended (when the camera saw the tool)."""
        seen = attempt.seen
        if seen is None:
            return
        self._write_correction(
            "online",
            atom,
            attempt,
            measured={**seen.to_json(), "frames": attempt.frames},
            changed={
                "goal_shift_mm": [round(-float(v) * 1000, 2) for v in attempt.applied_offset],
                "goal_shift_norm_mm": round(float(np.linalg.norm(attempt.applied_offset)) * 1000, 2),
                "from_prior_mm": round(float(np.linalg.norm(attempt.prior_offset)) * 1000, 2),
            },
            message=f"the camera saw {attempt.arm}'s tool {np.linalg.norm(seen.offset) * 1000:.1f} mm from where its "
            f"kinematics put it; the grasp goal was moved {np.linalg.norm(attempt.applied_offset) * 1000:.1f} mm "
            f"to make up for it.",
        )

    def after_failed_grasp(self, failure: Failure) -> None:
        """After a failed grasp and re-sensing: note where the ring is now (the evidence of
        whether the jaws touched it), for the retry's correction."""
        ring = failure.action[:-1].split(",")[-1]
        earlier = self.sup.grasps.earlier(ring)
        s = self.sup.situation.rings.get(ring)
        if earlier and s is not None and self.sup.situation.visible(ring):
            earlier[-1].centre_after = s.centre.copy()

    def after_refused_motion(self, failure: Failure) -> None:
        """After an approach to a ring was refused (a joint limit on its way): the grasp it
        headed for counts as a failed attempt, so the next approach chooses another one (the
        retry rule: never the identical command; the log's retry correction says so)."""
        if not failure.action.startswith("move(") or ",ring," not in failure.action:
            return
        arm = failure.action[len("move(") :].split(",")[0]
        attempt = self.pending.pop(arm, None)
        if attempt is not None:
            attempt.held = False
            self.sup.grasps.add(attempt)

    def _move_ring(self, act: Any, arm_name: str, ring: str) -> ActionRun | Failure:
        sup, sa = self.sup, self.sup.situation
        T_ring = sa.ring_transform(ring)
        if T_ring is None:
            return Failure("ring_not_retrieved", act.atom, f"the {ring} ring is not in view.", sup.clock.time)
        s = sa.rings.get(ring)
        reach = sup.reach.get(arm_name)
        on = ring_on_peg(T_ring[:3, 3], sa.pegs)
        # the geometry of the grasp keeps clear of unseen pegs too (the facts do not name them)
        pegs = sup.safety_pegs()
        sits_on = ring_on_peg(T_ring[:3, 3], pegs)
        earlier = sup.grasps.earlier(ring) if sa.holder(ring) is None else []
        prior = sup.grasps.offset(arm_name)
        # the middle of the pinch's vertical window for a ring on the board, or the lowering
        # with which this arm's last grasp held
        on_board = sits_on is None and T_ring[2, 3] < ON_BOARD_HEIGHT
        base_lowering = sup.grasps.lowerings.get(arm_name, BOARD_LOWERING if on_board else 0.0)
        points = s.points if s is not None else None
        clear = sup.grasp_clear.get(arm_name)

        def choose(can_reach: Any) -> Any:
            return choose_grasp(
                T_ring[:3, 3],
                T_ring[:3, 2],
                pegs,
                points,
                can_reach,
                prior,
                earlier,
                HOLD_ANGLE,
                own_peg=sits_on,
                base_lowering=base_lowering,
            )

        # a grasp at which the instrument's shaft or wrist would brush a peg comes last
        choice = None if clear is None else choose(lambda T: (reach is None or reach(T)) and clear(T, pegs))
        instrument_clear = choice is not None
        choice = choice or choose(reach)
        if choice is None:
            why = (
                f"no grasp of the {ring} ring is within {arm_name}'s joint limits"
                if not earlier
                else f"no grasp of the {ring} ring within {arm_name}'s joint limits and clear of the pegs is "
                f"{math.degrees(MIN_ANGLE_CHANGE):.0f} deg and {MIN_COMMAND_CHANGE * 1000:.0f} mm from each of the "
                f"{len(earlier)} failed attempts"
            )
            return Failure("ring_unreachable", act.atom, why + ".", sup.clock.time)
        attempt = GraspAttempt(
            ring,
            arm_name,
            choice.angle,
            T_ring[:3, 3].copy(),
            T_ring[:3, 2].copy(),
            choice.command,
            lowering=choice.lowering,
            prior_offset=prior.copy(),
            applied_offset=prior.copy(),
        )
        self.pending[arm_name] = attempt
        if earlier:
            self._log_retry(act.atom, attempt, earlier, choice.difference)
        state = {"angle": choice.angle, "centre": T_ring[:3, 3].copy(), "T": choice.target}

        def target_now() -> np.ndarray:
            # follow the ring online: same grasp angle on the ring's new pose; choose again
            # when that grasp falls out of reach
            Tr = sa.ring_transform(ring)
            if Tr is None or np.linalg.norm(Tr[:3, 3] - state["centre"]) < 2e-4:
                return state["T"]
            state["centre"] = Tr[:3, 3].copy()
            T = grasp_transform(Tr[:3, 3], Tr[:3, 2], state["angle"])
            if reach is not None and not reach(shifted(T, attempt.applied_offset)):
                s2 = sa.rings.get(ring)
                again = grasp_target(Tr[:3, 3], Tr[:3, 2], pegs, s2.points if s2 else None, reach)
                if again is not None:
                    T, state["angle"] = again
            T[:3, 3] -= attempt.lowering * Tr[:3, 2]
            state["T"] = T
            return T

        online = OnlineCorrection(sup, arm_name, attempt)

        def goal() -> np.ndarray:
            return online(target_now())

        p = choice.target[:3, 3]
        # pegs beside the grasp point (the one the ring sits on, one it leans on) stay
        # obstacles with a small margin: the usual one would hold the tool off the goal
        beside = {
            peg for peg, xy in pegs.items() if math.hypot(p[0] - xy[0], p[1] - xy[1]) < BESIDE_PEG and p[2] < PEG_HEIGHT
        }
        tight = beside | ({sits_on} if sits_on else set())
        make: Callable[..., Executor] = approach_beside_peg if tight and p[2] < PEG_HEIGHT else MotionExecutor
        ex = make(
            sup.arms[arm_name],
            sup.dmps[arm_name]["move_ring"],
            goal,
            sup.obstacles_except(set(), tight=tight),
            act.atom,
            timing=sup.timing.get(arm_name),
        )
        ex = leaving_peg(sup.arms[arm_name], sa.arms[arm_name].tip, pegs, act.atom, sup.timing.get(arm_name), ex)
        sup.log.write(
            "target",
            sup.clock.time,
            atom=act.atom,
            grasp_angle_deg=round(math.degrees(choice.angle), 1),
            grasp_point_mm=[round(float(v) * 1000, 2) for v in choice.target[:3, 3]],
            offset_applied_mm=[round(float(v) * 1000, 2) for v in prior],
            attempt=len(earlier) + 1,
            instrument_clear_of_pegs=instrument_clear if clear is not None else None,
        )
        return ActionRun(act, [ex], check=lambda: check_move_ring(sa, act.atom, arm_name, ring, planned_peg=on))

    def _log_retry(self, atom: str, attempt: GraspAttempt, earlier: list[GraspAttempt], difference: float) -> None:
        """The correction of a retry: what the failed attempts showed, what changes."""
        last = earlier[-1]
        moved = None if last.centre_after is None else float(np.linalg.norm(last.centre_after - last.centre))
        measured = {
            "failed_attempts": len(earlier),
            "jaw_at_close_deg": None if last.jaw is None else round(math.degrees(last.jaw), 1),
            "closed_on_nothing": bool(last.jaw is not None and last.jaw < HOLD_ANGLE),
            "tool_at_close_mm": None
            if last.measured is None
            else [round(float(v) * 1000, 2) for v in last.measured[:3, 3]],
            "tool_from_command_mm": None
            if last.measured is None
            else round(float(np.linalg.norm(last.measured[:3, 3] - last.command[:3, 3])) * 1000, 2),
            "ring_moved_mm": None if moved is None else round(moved * 1000, 2),
            "tool_offset_seen": None if last.seen is None else last.seen.to_json(),
        }
        changed = {
            "grasp_angle_deg": [round(math.degrees(last.angle), 1), round(math.degrees(attempt.angle), 1)],
            "offset_applied_mm": [round(float(v) * 1000, 2) for v in attempt.applied_offset],
            "lowered_mm": round(attempt.lowering * 1000, 2),
            "command_difference_mm": round(difference * 1000, 2),
            "min_command_difference_mm": MIN_COMMAND_CHANGE * 1000,
        }
        self._write_correction(
            "retry",
            atom,
            attempt,
            measured=measured,
            changed=changed,
            message=f"retry {len(earlier) + 1} of the {attempt.ring} ring: grasp at "
            f"{math.degrees(attempt.angle):.0f} deg instead of {math.degrees(last.angle):.0f} deg, "
            f"{np.linalg.norm(attempt.applied_offset) * 1000:.1f} mm tool offset made up for, "
            f"{attempt.lowering * 1000:.1f} mm lower; the command is {difference * 1000:.1f} mm from "
            f"every earlier one.",
        )

    def _move_center(self, act: Any, main: str) -> ActionRun | Failure:
        sup, sa = self.sup, self.sup.situation
        ring = sa.held.get(main)
        if ring is None:
            return Failure("ring_fallen", act.atom, f"{main} holds no ring to bring to the centre.", sup.clock.time)
        free = other_arm(main)
        T_main, T_free, T_ring_planned = handover_targets(sup.arm_sides[main], sa.arms[main].tip, sa.T_tip_ring[main])
        ex_main = MotionExecutor(
            sup.arms[main],
            sup.dmps[main]["move_center"],
            lambda: T_main,
            sup.obstacles_except(set()),
            act.atom,
            timing=sup.timing.get(main),
        )
        state = _HandoverGrasp(T_free)
        # a hand-over grasp that failed before: the free arm's approach is corrected online and
        # lowered after jaws that closed on nothing; it is not turned to another point of the
        # ring (HANDOVER_TURN: turning it made the free arm's joints jump, in a-transfer 24
        # control cycles commanded faster than the joints follow)
        earlier = [a for a in sup.grasps.earlier(ring) if a.arm == free and a.handover]
        turn = handover_turn(len(earlier)) if HANDOVER_TURN else 0.0
        if turn is None:
            return Failure(
                "ring_unreachable",
                act.atom,
                f"{free} failed {len(earlier)} hand-over grasps of the {ring} ring "
                f"and has no grasp point left that differs from every one.",
                sup.clock.time,
            )
        lower = lowering_after(earlier, HOLD_ANGLE)
        attempt = GraspAttempt(
            ring,
            free,
            turn,
            np.zeros(3),
            np.array([0.0, 0.0, 1.0]),
            T_free,
            lowering=lower,
            prior_offset=sup.grasps.offset(free).copy(),
            applied_offset=sup.grasps.offset(free).copy(),
            handover=True,
        )
        self.pending[free] = attempt
        online = OnlineCorrection(sup, free, attempt)

        def arrived() -> bool:
            # once the ring has arrived, grasp where a frame taken since shows it, opposite
            # the main arm's jaws (or, with no such frame in time, where it was meant to be)
            done_at = ex_main.done_at  # set when the main arm's gesture is done
            if ex_main.status == "done" and done_at is not None and not state.final:
                s = sa.rings.get(ring)
                sighting = s if s is not None and sa.visible(ring) and s.time >= done_at else None
                seen = sighting is not None
                if sighting is not None or sup.clock.time - done_at > HANDOVER_FRAME_WAIT_S:
                    T = (
                        opposite_grasp(sighting.transform(), sa.arms[main].tip, turn=turn)
                        if sighting is not None
                        else state.T
                    )
                    T[:3, 3] += lower * T[:3, 2]  # tool z is the approach: lower along it
                    sup.log.write(
                        "target",
                        sup.clock.time,
                        atom=f"{free} to the hand-over ({act.atom})",
                        ring_seen=seen,
                        correction_mm=round(float(np.linalg.norm(T[:3, 3] - state.T[:3, 3])) * 1000, 2),
                        grasp_point_mm=[round(float(v) * 1000, 2) for v in T[:3, 3]],
                        turn_deg=round(math.degrees(turn), 1),
                        lowered_mm=round(lower * 1000, 2),
                        attempt=len(earlier) + 1,
                    )
                    state.T, state.final = T, True
                    Tr = sighting.transform() if sighting is not None else T_ring_planned
                    attempt.centre, attempt.normal = Tr[:3, 3].copy(), Tr[:3, 2].copy()
                    if earlier:
                        diff = command_difference(shifted(T, attempt.applied_offset), Tr[:3, 3], Tr[:3, 2], earlier)
                        sup.log.write(
                            "correction",
                            sup.clock.time,
                            kind="retry",
                            atom=act.atom,
                            arm=free,
                            ring=ring,
                            measured={
                                "failed_attempts": len(earlier),
                                "handover": True,
                                "jaw_at_close_deg": round(math.degrees(earlier[-1].jaw or 0.0), 1),
                                "closed_on_nothing": closed_on_nothing(earlier[-1], HOLD_ANGLE),
                            },
                            changed={
                                "grasp_angle_deg": [
                                    round(math.degrees(earlier[-1].angle), 1),
                                    round(math.degrees(turn), 1),
                                ],
                                "offset_applied_mm": [round(float(v) * 1000, 2) for v in attempt.applied_offset],
                                "lowered_mm": round(lower * 1000, 2),
                                "command_difference_mm": round(diff * 1000, 2),
                                "min_command_difference_mm": MIN_COMMAND_CHANGE * 1000,
                            },
                            message=f"hand-over retry {len(earlier) + 1}: {free} grasps {math.degrees(turn):.0f} deg "
                            f"from the point opposite {main}'s jaws, {lower * 1000:.1f} mm lower.",
                        )
                else:
                    sup.request_frame(sup.clock.time)
            return state.final

        wait_at = handover_standoff(T_free)

        def standoff() -> np.ndarray:
            # the free arm waits back along its approach, clear of the ring's path (jaws,
            # as bodies, parked at the grasp point stop the arriving ring and tilt it); the
            # descent's line takes up the correction to where the ring is seen, so the
            # waiting pose does not jump with it
            if arrived():
                online(state.T)  # the tool offset is measured while the free arm waits near the ring
            return wait_at

        timing = sup.timing.get(free)
        ex_wait = MotionExecutor(
            sup.arms[free],
            sup.dmps[free]["move_ring"],
            standoff,
            sup.obstacles_except(set()),
            f"{free} to the hand-over",
            timing=timing,
            goal_final=arrived,
        )
        ex_descend = LineExecutor(
            sup.arms[free],
            lambda: online(state.T),
            None if timing is not None else HANDOVER_DESCENT_S,
            f"{free} descends to the ring",
            timing=timing,
        )
        ex_free = Sequence([ex_wait, ex_descend])
        return ActionRun(act, [ex_main, ex_free], check=lambda: check_carry(sa, act.atom, main, ring), helper=ex_free)

    def _release(self, act: Any, arm_name: str) -> ActionRun:
        sup, sa = self.sup, self.sup.situation
        arm = sup.arms[arm_name]
        ring = sa.held.get(arm_name)
        placing: tuple[str, str] | None = None  # (ring, peg) of a release over a peg
        T_ring = sa.predicted_ring(arm_name)
        if (
            ring is not None
            and T_ring is not None
            and sa.holder(ring) == arm_name
            and len([a for a, r in sa.held.items() if r == ring]) == 1
        ):
            near = min(
                sa.pegs,
                key=lambda p: math.hypot(T_ring[0, 3] - sa.pegs[p][0], T_ring[1, 3] - sa.pegs[p][1]),
                default=None,
            )
            if (
                near is not None
                and math.hypot(T_ring[0, 3] - sa.pegs[near][0], T_ring[1, 3] - sa.pegs[near][1]) < 0.004
            ):
                placing = (ring, near)

        def lift() -> np.ndarray:
            T = sa.arms[arm_name].tip.copy()
            T[2, 3] += RETREAT_LIFT
            return T

        timing = sup.timing.get(arm_name)
        parts = [
            JawExecutor(arm, False, act.atom, until=RELEASE_CLEAR_ANGLE),
            LineExecutor(arm, lift, None if timing is not None else RETREAT_LIFT_S, f"{arm_name} lifts", timing=timing),
        ]
        seq = Sequence(parts, on_done={0: lambda: sa.mark_release(arm_name)})

        def home() -> LineExecutor:
            return LineExecutor(
                arm,
                sup.homes[arm_name],
                None if timing is not None else RETREAT_HOME_S,
                f"{arm_name} returns home",
                timing=timing,
            )

        if placing is None:
            return ActionRun(act, [seq], retreat=home)

        placed, peg = placing

        def finish(final: bool) -> Any:
            # judged from a frame taken after the lift; a ring not yet seen on the peg is
            # looked at again from a frame taken once the tool is home
            s = sa.rings.get(placed)
            seen_on = s is not None and sa.visible(placed) and ring_on_peg(s.centre, sa.pegs) == peg
            if not final and not seen_on:
                return UNDECIDED
            return check_placement(sa, act.atom, placed, peg)

        return ActionRun(act, [seq], finish=finish, needs_frame=True, retreat=home)


__all__ = [
    "ABOVE_PEG_CLEAR",
    "ActionBuilder",
    "DESCENT_S",
    "above_peg",
    "leaving_peg",
    "low_beside_peg",
    "approach_beside_peg",
    "ActionRun",
    "EXTRACT_S",
    "HANDOVER_DESCENT_S",
    "HANDOVER_FRAME_WAIT_S",
    "HANDOVER_STANDOFF",
    "RELEASE_CLEAR_ANGLE",
    "RETREAT_HOME_S",
    "RETREAT_LIFT",
    "RETREAT_LIFT_S",
    "UNDECIDED",
    "handover_standoff",
]

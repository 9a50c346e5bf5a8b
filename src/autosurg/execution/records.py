"""What the supervisor is configured with and what it records: config, action records,
the outcome of an episode, the recorder that stamps actions into it, and each action's
reason in words."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.world import InputError
from autosurg.world.scenario import MODES

if TYPE_CHECKING:
    from .log import EpisodeLog

#: How an episode can end (``Outcome.stop``).
STOPS = (
    "goal",
    "unreachable_rings",
    "unverified_goal",
    "no_plan",
    "replans_exhausted",
    "plan_limit",
    "time_budget",
    "runtime_failure",
)


@dataclass(frozen=True)
class SupervisorConfig:
    """Episode parameters.

    Attributes
    ----------
    mode : "sequential" or "parallel" (one action per arm per step)
    optimize : closest ring first among shortest plans
    sense_period : seconds between camera frames while acting
    max_replans : re-plans after failures before giving up
    time_budget : seconds of the clock for the whole episode, counted from its start:
        sensing, every plan's actions, recoveries and the final check (every waiting loop
        checks it, so none outlives it)
    plan_timeout : seconds per planning call
    step_budget : seconds per action, from its start
    settle_max : longest wait for the scene to come to rest when re-sensing (s)
    arm_clearance : distance (m) the two tool tips' paths keep when one arm's motion starts
        while the other's runs out of the plan's step (a retreat, or an action not of the
        same step; :mod:`.scheduler`): the safety monitor's 5 mm plus 5 mm for tracking and
        calibration errors
    frame_interval : shortest time between two camera frames (s): the camera's frame rate,
        which frames requested by an action (after a release, at a hand-over) respect
    """

    mode: str = "sequential"
    optimize: bool = False
    sense_period: float = 0.2
    max_replans: int = 8
    time_budget: float = 400.0
    plan_timeout: float = 30.0
    step_budget: float = 12.0
    settle_max: float = 2.0
    arm_clearance: float = 0.010
    frame_interval: float = 1.0 / 30.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"mode must be one of {', '.join(MODES)}, got {self.mode!r}.")
        positive = (self.sense_period, self.time_budget, self.plan_timeout, self.step_budget, self.frame_interval)
        if not all(math.isfinite(v) and v > 0 for v in positive) or self.max_replans < 0:
            raise InputError(
                "sense_period, time_budget, plan_timeout, step_budget and frame_interval must be positive "
                "and finite, and max_replans >= 0."
            )
        if not (math.isfinite(self.arm_clearance) and self.arm_clearance >= 0):
            raise InputError(f"arm_clearance must be a distance >= 0 in metres, got {self.arm_clearance!r}.")


@dataclass
class ActionRecord:
    """One executed action for the timeline: started at ``t0``, ended at ``t1`` (when it
    actually ended, not when its step did). ``status``: running, done, failed or stopped
    (interrupted by another action's failure or by the end of the episode)."""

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
        return {
            "plan": self.plan,
            "step": self.step,
            "arm": self.arm,
            "atom": self.atom,
            "t0": round(self.t0, 4),
            "t1": round(self.t1, 4),
            "status": self.status,
            "why": self.why,
            "helper": self.helper,
        }


@dataclass
class Outcome:
    """What an episode did (the supervisor's view; ground truth is judged by the caller).

    ``stop`` says how it ended (one of :data:`STOPS`); ``actions`` are the planned actions
    (and the free arm's approach at a hand-over, ``helper``), ``retreats`` the released arms'
    returns home, which are not planned actions (atom ``retreat(Arm)``)."""

    success: bool
    reason: str
    task_time: float
    stop: str = ""
    plans: list[dict] = field(default_factory=list)
    failures: list[dict] = field(default_factory=list)
    recoveries: list[dict] = field(default_factory=list)
    actions: list[ActionRecord] = field(default_factory=list)
    retreats: list[ActionRecord] = field(default_factory=list)  # released arms going home, in the background
    snapshots: list[tuple[float, str, np.ndarray]] = field(default_factory=list)
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    cycle_s: list[float] = field(default_factory=list)
    servo_s: list[float] = field(default_factory=list)
    cycles: int = 0
    frames: int = 0
    dropped_frames: int = 0
    t_start: float = 0.0  # when the task began (after a start-up phase such as the calibration)
    startup_s: float = 0.0  # simulated time of that start-up phase


class ActionRecorder:
    """Stamps actions into an episode's timeline (``Outcome.actions``) and its log.

    :meth:`start` opens the record of a planned action (``action_start`` logged, with why the
    planner chose it), :meth:`start_helper` the one of a hand-over's free arm; :meth:`end`
    stamps when it ended (``action_end``), once: a record already ended, or None, is left
    alone, so every path that stops an action may end it. ``under_way`` are the records
    started and not ended, oldest first.
    """

    def __init__(self, out: Outcome, log: EpisodeLog) -> None:
        self._out, self._log = out, log
        self._open: list[ActionRecord] = []

    @property
    def under_way(self) -> list[ActionRecord]:
        return list(self._open)

    def start(self, action: Any, plan: int, step: int, t: float) -> ActionRecord:
        """Open the record of planned ``action`` (a ``reasoning.Action``) of plan version
        ``plan`` at its ``step``, started at ``t`` (s)."""
        rec = ActionRecord(plan, step, action.arm, action.atom, t, why=action_why(action))
        self._out.actions.append(rec)
        self._open.append(rec)
        self._log.write(
            "action_start",
            t,
            plan=plan,
            step=step,
            arm=action.arm,
            atom=action.atom,
            why=rec.why,
            enabled_by=list(action.enabled_by),
            achieves=list(action.achieves),
            ends=list(action.ends),
        )
        return rec

    def start_helper(self, plan: int, step: int, arm: str, atom: str, t: float) -> ActionRecord:
        """Open the record of the free arm's approach at the hand-over of planned ``atom``
        (not logged: the planned action's start says it)."""
        rec = ActionRecord(plan, step, arm, f"approach ring at hand-over ({atom})", t, helper=True)
        self._out.actions.append(rec)
        self._open.append(rec)
        return rec

    def end(self, rec: ActionRecord | None, status: str, t: float) -> None:
        """Stamp ``rec``'s end at ``t`` (s) with ``status`` (done, failed, stopped) and log it."""
        if rec is None or rec not in self._open:
            return
        self._open.remove(rec)
        rec.t1, rec.status = t, status
        self._log.write(
            "action_end",
            t,
            plan=rec.plan,
            step=rec.step,
            arm=rec.arm,
            atom=rec.atom,
            status=status,
            helper=rec.helper,
        )


def _is_goal(fact: str) -> bool:
    args = fact[fact.find("(") + 1 : -1].split(",")
    return fact.startswith("on(") and len(args) == 4 and args[1] == args[3]


def action_why(action: Any) -> str:
    """Why the planner chose ``action`` (a ``reasoning.Action``), from its own fields: what
    held before its step and enabled it (``enabled_by``), what it made true (``achieves``; a
    ring on the peg of its colour is marked as the goal) and what it ended (``ends``;
    positions left out), e.g. ``step 5: release(psm1), as closed_gripper(psm1) held, so that
    on(ring,red,peg,red) (goal), not in_hand(psm1,ring,red).``"""
    text = f"step {action.step}: {action.atom}"
    if action.enabled_by:
        text += f", as {', '.join(action.enabled_by)} held"
    made = [fact + (" (goal)" if _is_goal(fact) else "") for fact in action.achieves]
    made += [f"not {fact}" for fact in action.ends if not fact.startswith("at(")]
    if made:
        text += f", so that {', '.join(made)}"
    return text + "."


__all__ = ["ActionRecord", "ActionRecorder", "Outcome", "STOPS", "SupervisorConfig", "action_why"]

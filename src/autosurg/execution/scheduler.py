"""One plan executed on the supervisor's clock: actions started by the dependency rule,
retreats run in the background, and a clearance check between the two arms' motions.

* **When an action starts** (:mod:`.schedule`): once the actions it depends on are done —
  in sequential mode the one before it, in parallel mode the earlier actions sharing an arm,
  a ring or a peg with it. An action is built (:class:`.actions.ActionBuilder`) when it
  starts, from the situation at that moment, and ticked in the same control cycle.
* **Retreats** (:class:`Retreats`, owned by the supervisor so they go on while it senses
  and plans between plans): a release ends once the jaw is open and the tool lifted clear of
  the ring (and, over a peg, the placement was seen); the return home is not part of the
  plan and runs in the background. It is skipped when the arm's next action can start at
  once, and cut short when that action starts later (the gesture starts from the retreat's
  last command: the measured pose of an arm still moving lags it by more than the joints
  move in a cycle), when an action fails or when the episode ends.
* **Clearance** (``SupervisorConfig.arm_clearance``): before a motion starts — a planned
  action or a retreat — its predicted tool-tip path is compared with what the other arm
  still has to do: the rest of its running motion (a planned action of another step, or a
  retreat), or where it stands while it waits to retreat. The two must stay ``arm_clearance``
  apart (whatever the timing, as whole paths are compared), otherwise the motion waits and
  is checked again (every :data:`RECHECK_CYCLES` cycles). Exempt are the actions of one
  plan step (the planner put them together), the two arms of a hand-over (one action) and
  jaw actions (the tip does not move). A retreat waits only for the other arm's running
  motions, so a waiting action and a waiting retreat cannot block each other; while an
  action waits, the other arm starts nothing of a later step, so neither arm can starve.

Every action has ``SupervisorConfig.step_budget`` seconds from its start. On a failure
every motion stops (retreats too) and the failure is returned to the supervisor.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from autosurg.awareness import Failure
from autosurg.world import ARMS, RING_COLOURS

from .actions import ActionRun
from .records import ActionRecord
from .scene_watch import SceneChange, SceneWatch
from .schedule import dependencies

if TYPE_CHECKING:  # the supervisor runs its plans here
    from .supervisor import Supervisor

#: Control cycles between two clearance checks of a waiting motion.
RECHECK_CYCLES = 4


@dataclass
class _Slot:
    """One planned action: its index in the plan, the actions it waits for, its run (built
    when it may start; kept while it waits for clearance), and, once it started, its record
    and the hand-over's free arm's (:meth:`.supervisor.Supervisor.start_action`)."""

    index: int
    action: Any
    deps: set[int]
    run: ActionRun | None = None
    record: ActionRecord | None = None
    helper_record: ActionRecord | None = None
    state: str = "pending"  # pending, running, done
    t0: float = 0.0
    blocked: bool = False
    blocked_at: int = 0  # control cycle of the last clearance check that failed

    @property
    def step(self) -> int:
        return self.action.step


@dataclass
class _Retreat:
    """A released arm's return home: waiting for clearance, or running."""

    arm: str
    step: int
    after: str
    executor: Any
    record: ActionRecord | None = None
    checked_at: int = -RECHECK_CYCLES


class Retreats:
    """The released arms' returns home, ticked on every control cycle of the supervisor
    (while a plan runs, and while it senses and plans between plans), each started once
    clear of the other arm's running motion and stopped when the arm's next action starts,
    when an action fails or when the episode ends."""

    def __init__(self, sup: Supervisor) -> None:
        self.sup = sup
        self.active: dict[str, _Retreat] = {}
        self.cycle = 0

    def __contains__(self, arm: str) -> bool:
        return arm in self.active

    def queue(self, arm: str, step: int, after: str, executor: Any) -> None:
        self.cancel(arm, "a new release")
        self.active[arm] = _Retreat(arm, step, after, executor)

    def remaining(self, arm: str) -> list[np.ndarray]:
        """Where ``arm``'s retreat still goes (its path), or where the arm waits to retreat."""
        r = self.active.get(arm)
        if r is None:
            return []
        if r.executor.t0 is not None:
            return [r.executor.predicted_path()]
        return [self.sup.arms[arm].measured_pose().position[None].copy()]

    def tick(self, t: float, dt: float, running_paths: Callable[[str], list[np.ndarray]] | None = None) -> None:
        """One control cycle; ``running_paths(arm)``: the point sets of that arm's running
        planned motions (none between plans)."""
        sup = self.sup
        self.cycle += 1
        for arm, r in list(self.active.items()):
            if r.executor.t0 is None:
                if self.cycle - r.checked_at < RECHECK_CYCLES:
                    continue
                r.checked_at = self.cycle
                mine = r.executor.predicted_path()
                others = [
                    p for o in ARMS if o != arm for p in (running_paths(o) if running_paths else []) + self._running(o)
                ]
                if any(min_distance(mine, p) < sup.config.arm_clearance for p in others):
                    continue
                r.record = ActionRecord(
                    sup.plan_version,
                    r.step,
                    arm,
                    f"retreat({arm})",
                    t,
                    why=f"back home after {r.after}, in the background",
                )
                sup.out.retreats.append(r.record)
                sup.log.write("retreat_start", t, plan=sup.plan_version, arm=arm, after=r.after)
            status = r.executor.tick(t, dt)
            if status != "running":
                self._end(arm, "done" if status == "done" else "failed", r.executor.failure)

    def _running(self, arm: str) -> list[np.ndarray]:
        r = self.active.get(arm)
        return [r.executor.predicted_path()] if r is not None and r.executor.t0 is not None else []

    def _end(self, arm: str, status: str, why: str = "") -> None:
        r = self.active.pop(arm)
        if r.record is not None:
            r.record.t1, r.record.status = self.sup.clock.time, status
            self.sup.log.write(
                "retreat_end", r.record.t1, plan=r.record.plan, arm=arm, status=status, **({"why": why} if why else {})
            )

    def cancel(self, arm: str, why: str) -> np.ndarray | None:
        """Stop ``arm``'s retreat where it is (the next servo command takes over); returns
        the retreat's last command T_world_tip (4, 4) if it had started moving, else None."""
        if arm not in self.active:
            return None
        commanded = self.active[arm].executor.commanded
        self._end(arm, "stopped", why)
        return commanded

    def cancel_all(self, why: str) -> None:
        for arm in list(self.active):
            self.cancel(arm, why)


def min_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance (m) between two point sets (n, 3) and (m, 3)."""
    if len(a) == 0 or len(b) == 0:
        return np.inf
    d = a[:, None, :] - b[None, :, :]
    return float(np.sqrt(np.min(np.einsum("ijk,ijk->ij", d, d))))


def _executor_arms(run: ActionRun) -> dict[str, list]:
    """The executors of a run by the name of the arm they drive."""
    out: dict[str, list] = {}
    for ex in run.executors:
        arm = ex.parts[0].arm if hasattr(ex, "parts") else ex.arm
        out.setdefault(arm.name, []).append(ex)
    return out


@dataclass
class PlanRun:
    """Executes one plan (``reasoning.PlanResult``) for a :class:`.supervisor.Supervisor`;
    ``facts`` are the sensed facts (ASP atoms) it was planned from."""

    sup: Supervisor
    result: Any
    facts: list[str]
    slots: list[_Slot] = field(default_factory=list)
    cycle: int = 0
    #: a confirmed scene change: no new action starts, and the plan ends once none runs
    change: SceneChange | None = None

    def __post_init__(self) -> None:
        acts = list(self.result.actions)
        deps = dependencies(acts, self.sup.config.mode, self.facts)
        self.slots = [_Slot(i, a, d) for i, (a, d) in enumerate(zip(acts, deps, strict=True))]
        self.watch = SceneWatch.of(self.sup.sa) if self.sup.sa is not None else None

    def _touched_rings(self) -> set[str]:
        """Rings named by this plan's actions that have started."""
        out = set()
        for s in self.slots:
            if s.state != "pending":
                out |= {c for c in RING_COLOURS if f"ring,{c}" in s.action.atom}
        return out

    def _watch_scene(self, t: float) -> None:
        if self.watch is None or self.change is not None:
            return
        change = self.watch.update(self.sup.sa, t, self._touched_rings())
        if change is not None:
            self.change = change
            running = [s.action.atom for s in self.slots if s.state == "running"]
            self.sup.log.write("scene_change", t, **change.to_json(), running=running)

    # ------------------------------------------------------------------ the loop
    def run(self) -> Failure | SceneChange | None:
        """None when every action is done, the first failure, or a confirmed scene change
        (:mod:`.scene_watch`) once the actions under way have finished."""
        sup = self.sup
        dt = sup.clock.dt
        while True:
            if all(s.state == "done" for s in self.slots):
                return None  # retreats still under way go on while the supervisor senses
            if self.change is not None and not any(s.state == "running" for s in self.slots):
                return self.change
            sup._advance()
            self.cycle += 1
            c0 = time.perf_counter()
            servo0 = sum(a.servo_time for a in sup.arms.values())
            sensor0 = sup.sensor.time_s  # capture + perception, excluded from the cycle cost
            sup.measure()
            t = sup.clock.time
            if t >= sup._next_sense and sup._sense():
                self._watch_scene(t)
            failure = self._tick_running(t, dt)
            if failure is None and self.change is None:
                failure = self._start_ready(t, dt)
            if failure is None:
                sup.retreats.tick(t, dt, lambda arm: self._remaining(arm, None, retreats=False))
            servo = sum(a.servo_time for a in sup.arms.values()) - servo0
            sup.out.cycle_s.append(time.perf_counter() - c0 - (sup.sensor.time_s - sensor0) - servo)
            sup.out.servo_s.append(servo)
            sup._record()
            for obs in sup.observers:
                obs(sup)
            if failure is not None:
                return failure

    def _tick_running(self, t: float, dt: float) -> Failure | None:
        sup = self.sup
        for slot in self.slots:
            run = slot.run
            if slot.state != "running" or run is None:  # a running slot always has its run
                continue
            failure = run.tick(t, dt, sup)
            if run.helper is not None and run.helper.status == "done":
                sup.close_action(slot.helper_record, "done")
            if failure is None and not run.done and t - slot.t0 > sup.config.step_budget:
                failure = Failure(
                    "timeout", slot.action.atom, f"the action did not finish within {sup.config.step_budget:g} s.", t
                )
            if failure is not None:
                return self._fail(failure, slot)
            if run.done:
                slot.state = "done"
                sup.close_action(slot.record, "done")
                if run.retreat is not None and not run.retreated:
                    self._queue_retreat(slot, run.retreat)
        return None

    # ------------------------------------------------------------------ starting actions
    def _ready(self, slot: _Slot) -> bool:
        return slot.state == "pending" and all(self.slots[j].state == "done" for j in slot.deps)

    def _start_ready(self, t: float, dt: float) -> Failure | None:
        sup = self.sup
        waiting_step = None  # earliest step of an action waiting for clearance
        for slot in self.slots:
            if not self._ready(slot):
                continue
            if waiting_step is not None and slot.step > waiting_step and self._other_arm_of(slot, waiting_step):
                continue  # an earlier action of the other arm waits for clearance: it goes first
            if slot.blocked and self.cycle - slot.blocked_at < RECHECK_CYCLES:
                waiting_step = slot.step if waiting_step is None else min(waiting_step, slot.step)
                continue
            run = slot.run if slot.run is not None else sup._builder.make(slot.action)
            if isinstance(run, Failure):  # it cannot start: logged as started and failed at once
                sup.close_action(sup.open_action(slot.action, slot.step), "failed")
                return self._fail(run, None)
            arms = _executor_arms(run)
            moving = {a: [ex for ex in exs if ex.moves] for a, exs in arms.items()}
            if not self._clear(moving, slot.step, exclude=set(arms)):
                if not slot.blocked:
                    sup.log.write(
                        "observation",
                        t,
                        message=f"{slot.action.atom} waits: the other arm's motion is within "
                        f"{sup.config.arm_clearance * 1000:g} mm of its path.",
                    )
                slot.run, slot.blocked, slot.blocked_at = run, True, self.cycle
                waiting_step = slot.step if waiting_step is None else min(waiting_step, slot.step)
                continue
            for arm, exs in arms.items():  # the arm's own retreat gives way to its next action
                commanded = sup.retreats.cancel(arm, "its next action starts")
                if commanded is not None:  # the arm may still be moving: go on from its command
                    for ex in exs:
                        ex.start_from(commanded)
            slot.blocked = False
            slot.run, slot.state, slot.t0 = run, "running", t
            slot.record, slot.helper_record = sup.start_action(run, slot.step)
            failure = run.tick(t, dt, sup)
            if failure is not None:
                return self._fail(failure, slot)
        return None

    def _other_arm_of(self, slot: _Slot, step: int) -> bool:
        """Whether an action of ``step`` waiting for clearance belongs to another arm."""
        return any(s.blocked and s.step == step and s.action.arm != slot.action.arm for s in self.slots)

    def _clear(self, arms: dict[str, list], step: int | None, exclude: set[str]) -> bool:
        """Whether the motions of ``arms`` (arm -> executors, not started) keep the
        clearance from what the other arm still has to do (module docstring)."""
        mine = [p for exs in arms.values() for ex in exs for p in [ex.predicted_path()]]
        if not mine:
            return True
        path = np.concatenate(mine, axis=0)
        limit = self.sup.config.arm_clearance
        for other in ARMS:
            if other in exclude:
                continue
            for theirs in self._remaining(other, step):
                if min_distance(path, theirs) < limit:
                    return False
        return True

    def _remaining(self, arm: str, step: int | None, retreats: bool = True) -> list[np.ndarray]:
        """What ``arm`` still has to do, as tool-tip point sets: its running motions not of
        ``step`` and (with ``retreats``) its retreat, running or waiting to start."""
        out = []
        for slot in self.slots:
            if slot.state == "running" and slot.step != step and slot.run is not None:
                for ex in _executor_arms(slot.run).get(arm, []):
                    if ex.status == "running" and ex.moves:
                        out.append(ex.predicted_path())
        if retreats:
            out += self.sup.retreats.remaining(arm)
        return out

    # ------------------------------------------------------------------ retreats
    def _queue_retreat(self, slot: _Slot, retreat: Callable[[], Any]) -> None:
        arm = slot.action.arm
        nxt = next((s for s in self.slots if s.state == "pending" and arm in _plan_arms(s.action)), None)
        if nxt is not None and self._ready(nxt):
            return  # the arm's next action starts now: no point going home first
        self.sup.retreats.queue(arm, slot.step, slot.action.atom, retreat())

    # ------------------------------------------------------------------ failures
    def _fail(self, failure: Failure, failed: _Slot | None) -> Failure:
        sup = self.sup
        for slot in self.slots:
            if slot.state != "running":
                continue
            sup.close_action(slot.record, "failed" if slot is failed else "stopped")
            helper = slot.run.helper if slot.run is not None else None
            helper_failed = slot is failed and helper is not None and helper.status == "failed"
            sup.close_action(slot.helper_record, "failed" if helper_failed else "stopped")
            slot.state = "stopped"
        sup.retreats.cancel_all("an action failed")
        return failure


def _plan_arms(action: Any) -> set[str]:
    """The arms a planned action moves (a hand-over move moves both)."""
    from autosurg.world import other_arm

    return {action.arm, other_arm(action.arm)} if action.kind == "move_center" else {action.arm}


__all__ = ["PlanRun", "Retreats", "min_distance"]

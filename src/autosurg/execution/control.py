"""A person's controls over a running supervisor: pause, resume, abort, approve each plan,
step one action at a time, inject a fault (the console, :mod:`autosurg.console`, sends them).

The supervisor checks a :class:`SupervisorControl` at three points, all in its own thread:

* every control cycle (:meth:`SupervisorControl.cycle`, from ``Supervisor._advance``): the
  requests queued since the last cycle are applied and logged; while paused the supervisor
  holds there;
* when a plan is made (:meth:`SupervisorControl.review_plan`): in approve-each-plan mode it
  holds until the person accepts that plan version (an empty plan, the goal, needs none);
* before an action starts (:meth:`SupervisorControl.action_starting`): in step mode one
  action starts per "step" request; the next one holds until the following request.

Holding: the supervisor's clock does not advance while it holds, so its motions (timed on
that clock) resume where they stopped; a :class:`PausableClock` advances the world meanwhile
(``hold()``: one control cycle of the world, paced to real time) with the arms' last servo
commands, so the arms stay where they were commanded (a real arm's ``servo_cp`` goal is one
tick away) while the rest of the world (a slipping ring, a person's hand) goes on.

Every request applied is logged as a ``control`` record: ``action``, ``who``, ``at_utc``
(wall-clock time, ISO 8601) and ``detail``. Abort raises :class:`Aborted` (a
:class:`.errors.RunFailure`), so the supervisor stops safely, holds the arms and ends the
episode as not successful; the report is written as for any runtime failure.
"""

from __future__ import annotations

import bisect
import threading
import time
from collections import deque
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from .errors import RunFailure

#: Requests a person may send (``inject`` takes a fault ``kind``).
ACTIONS: tuple[str, ...] = (
    "pause",
    "resume",
    "abort",
    "approve",
    "approve_mode_on",
    "approve_mode_off",
    "step",
    "step_mode_off",
    "inject",
)


class Aborted(RunFailure):
    """The person at the console aborted the episode."""

    stop = "aborted"

    def __init__(self, who: str) -> None:
        super().__init__("aborted", f"the episode was aborted from the console by {who}.")


class PausableClock:
    """Wraps a clock (``step()``, ``time``, ``dt``) so that time held does not count.

    ``time`` is the inner clock's time less the time spent in :meth:`hold`; ``hold()`` runs
    one control cycle of the inner clock (the world goes on, the arms keep their last
    command) and sleeps so that holding runs at most at real time. What happens in the
    world meanwhile (a fault firing) is stamped with the inner clock's time:
    :meth:`outer_time` maps it to the supervisor's, so that one log has one time base.
    """

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.dt = inner.dt
        self.held_s = 0.0
        self._last_hold = 0.0
        # the holds, merged when contiguous: inner start and end times, time held before each
        self._hold_t0: list[float] = []
        self._hold_t1: list[float] = []
        self._held_before: list[float] = []

    @property
    def time(self) -> float:
        return self.inner.time - self.held_s

    def outer_time(self, inner_t: float) -> float:
        """The supervisor's time (s) at inner clock time ``inner_t``: during a hold, the time
        the hold started at (the supervisor's clock stood still)."""
        i = bisect.bisect_right(self._hold_t0, inner_t) - 1
        if i < 0:
            return inner_t
        t0, t1, before = self._hold_t0[i], self._hold_t1[i], self._held_before[i]
        if inner_t < t1:
            return t0 - before
        return inner_t - before - (t1 - t0)

    def step(self) -> None:
        self.inner.step()

    def hold(self) -> None:
        t0 = self.inner.time
        self.inner.step()
        t1 = self.inner.time
        if self._hold_t1 and abs(self._hold_t1[-1] - t0) < 1e-12:
            self._hold_t1[-1] = t1  # the same hold goes on
        else:
            self._hold_t0.append(t0)
            self._hold_t1.append(t1)
            self._held_before.append(self.held_s)
        self.held_s += t1 - t0
        wait = self.dt - (time.perf_counter() - self._last_hold)
        if wait > 0:
            time.sleep(wait)
        self._last_hold = time.perf_counter()


class SupervisorControl:
    """Thread-safe requests from a person, applied in the supervisor's thread.

    Parameters
    ----------
    approve_plans : start in approve-each-plan mode
    inject : optional ``inject(kind) -> str``, called in the supervisor's thread, that makes
        the world inject a fault of that kind now and returns what it did (one sentence)
    """

    def __init__(self, approve_plans: bool = False, inject: Callable[[str], str] | None = None) -> None:
        self._lock = threading.Lock()
        self._requests: deque[tuple[str, dict, str, str]] = deque()
        self.inject = inject
        self.paused = False
        self.approve_plans = bool(approve_plans)
        self.step_mode = False
        self._step_credit = 0
        self._approved: set[int] = set()
        self.waiting_for: str = ""  # what a hold waits for: "", "resume", "approval of plan N", "step"
        self._abort_by: str | None = None
        #: wall seconds the checks cost the supervisor's thread when they did not hold
        self.cost_s = 0.0
        self._raised = False
        #: ``f(state dict)`` called (in the supervisor's thread) whenever the state changes
        self.listeners: list[Callable[[dict], None]] = []
        #: ``f(run)`` called when an action is about to start (the console draws its path)
        self.action_listeners: list[Callable[[Any], None]] = []

    # ------------------------------------------------------------ any thread
    def request(self, action: str, who: str, **args: Any) -> None:
        """Queue a request (from any thread); applied at the supervisor's next check."""
        if action not in ACTIONS:
            raise ValueError(f"Expected a control action in {', '.join(ACTIONS)}, got {action!r}.")
        at = datetime.now(UTC).isoformat(timespec="milliseconds")
        with self._lock:
            self._requests.append((action, dict(args), str(who), at))

    def state(self) -> dict:
        """The controls' state, for display."""
        return {
            "paused": self.paused,
            "approve_plans": self.approve_plans,
            "step_mode": self.step_mode,
            "waiting_for": self.waiting_for,
            "aborted": self._abort_by is not None,
        }

    # ------------------------------------------------------------ supervisor thread
    def _drain(self, sup: Any) -> None:
        with self._lock:
            todo = list(self._requests)
            self._requests.clear()
        if not todo:
            return
        for action, args, who, at in todo:
            detail = self._apply(sup, action, args, who)
            sup.log.write(
                "control",
                sup.clock.time,
                action=action,
                who=who,
                at_utc=at,
                detail=detail,
                **({"args": args} if args else {}),
            )
        self._changed()

    def _apply(self, sup: Any, action: str, args: dict, who: str) -> str:
        if action == "pause":
            self.paused = True
            return "the arms hold their last commanded pose until resumed."
        if action == "resume":
            self.paused, self.step_mode = False, False
            return "the supervisor goes on."
        if action == "abort":
            self._abort_by = who
            return "stop safely: every motion stops, the arms hold, the report is written."
        if action == "approve":
            v = int(args.get("plan", sup.plan_version))
            self._approved.add(v)
            return f"plan {v} accepted."
        if action in ("approve_mode_on", "approve_mode_off"):
            self.approve_plans = action.endswith("on")
            return "each new plan waits for approval." if self.approve_plans else "plans run without approval."
        if action == "step":
            self.step_mode, self.paused = True, False
            self._step_credit += 1
            return "one more action may start."
        if action == "step_mode_off":
            self.step_mode = False
            return "actions start without waiting for a step."
        # inject
        kind = str(args.get("kind", ""))
        if self.inject is None:
            return f"no fault injector: {kind} not injected."
        return self.inject(kind)

    def _changed(self) -> None:
        st = self.state()
        for f in self.listeners:
            f(st)

    def _check_abort(self) -> None:
        if self._abort_by is not None and not self._raised:
            self._raised = True
            self.paused = False
            self.waiting_for = ""
            raise Aborted(self._abort_by)

    def _hold(self, sup: Any, until: Callable[[], bool], what: str) -> None:
        """Hold (clock held, arms on their last command) until ``until()`` or an abort."""
        t0 = time.perf_counter()
        self._drain(sup)
        self._check_abort()
        if until():
            self.cost_s += time.perf_counter() - t0
            return
        self.waiting_for = what
        self._changed()
        hold = getattr(sup.clock, "hold", None)
        try:
            while not until():
                if hold is not None:
                    hold()
                else:
                    time.sleep(sup.clock.dt)
                self._drain(sup)
                self._check_abort()
        finally:
            self.waiting_for = ""
            self._changed()

    def cycle(self, sup: Any) -> None:
        """Every control cycle: apply requests; hold while paused."""
        self._hold(sup, lambda: not self.paused, "resume")

    def review_plan(self, sup: Any, plan: dict) -> None:
        """A new plan (``plan``: the plan document, with ``version`` and ``actions``): in
        approve-each-plan mode, hold until it is accepted."""
        v = int(plan["version"])
        if not plan.get("actions"):
            return
        self._hold(sup, lambda: not self.approve_plans or v in self._approved, f"approval of plan {v}")

    def action_starting(self, sup: Any, run: Any) -> None:
        """An action is about to start: in step mode, hold until a step request allows it."""
        for f in self.action_listeners:
            f(run)

        def allowed() -> bool:
            return not self.step_mode or self._step_credit > 0

        self._hold(sup, allowed, "step")
        if self.step_mode:
            self._step_credit -= 1


__all__ = ["ACTIONS", "Aborted", "PausableClock", "SupervisorControl"]

"""SupervisorControl on its own: requests from another thread are applied and logged in the
supervisor's thread; pause, approval and step hold on a held clock; abort raises once."""

from __future__ import annotations

import threading
import time

import pytest

from autosurg.execution.control import Aborted, PausableClock, SupervisorControl
from autosurg.execution.log import EpisodeLog


class _Inner:
    """A world clock: one 5 ms cycle per step (counts its steps)."""

    dt = 0.005

    def __init__(self) -> None:
        self.steps = 0

    @property
    def time(self) -> float:
        return self.steps * self.dt

    def step(self) -> None:
        self.steps += 1


class _Sup:
    def __init__(self) -> None:
        self.clock = PausableClock(_Inner())
        self.log = EpisodeLog()
        self.plan_version = 1


def _later(fn, delay: float = 0.1) -> threading.Thread:
    th = threading.Thread(target=lambda: (time.sleep(delay), fn()))
    th.start()
    return th


def test_pause_holds_the_supervisors_time_while_the_world_steps():
    sup, ctl = _Sup(), SupervisorControl()
    ctl.request("pause", "tester")
    th = _later(lambda: ctl.request("resume", "tester"), 0.2)
    t0 = sup.clock.time
    ctl.cycle(sup)  # returns only once resumed
    th.join()
    assert sup.clock.inner.steps > 0, "the world was stepped while paused"
    assert sup.clock.time == pytest.approx(t0), "held time does not count on the supervisor's clock"
    assert [r["action"] for r in sup.log.events("control")] == ["pause", "resume"]
    assert all(r["who"] == "tester" and r["at_utc"].endswith("+00:00") for r in sup.log.events("control"))


def test_approval_waits_for_its_plan_version_and_an_empty_plan_needs_none():
    sup, ctl = _Sup(), SupervisorControl(approve_plans=True)
    ctl.review_plan(sup, {"version": 1, "actions": []})  # the goal: nothing to approve
    assert sup.clock.inner.steps == 0
    th = _later(lambda: ctl.request("approve", "tester", plan=2))
    seen = []
    ctl.listeners.append(lambda st: seen.append(st["waiting_for"]))
    ctl.review_plan(sup, {"version": 2, "actions": [{"atom": "x"}]})
    th.join()
    assert "approval of plan 2" in seen and sup.clock.inner.steps > 0
    assert sup.log.events("control")[0]["detail"] == "plan 2 accepted."


def test_step_mode_lets_one_action_start_per_request():
    sup, ctl = _Sup(), SupervisorControl()
    ctl.request("step", "tester")
    ctl.cycle(sup)
    ctl.action_starting(sup, object())  # the step's credit: starts at once
    steps = sup.clock.inner.steps
    th = _later(lambda: ctl.request("step", "tester"), 0.15)
    ctl.action_starting(sup, object())  # holds until the next step
    th.join()
    assert sup.clock.inner.steps > steps


def test_abort_raises_once_from_any_hold_and_injection_is_called():
    sup = _Sup()
    injected = []
    ctl = SupervisorControl(approve_plans=True, inject=lambda k: injected.append(k) or f"{k} done")
    ctl.request("inject", "tester", kind="slip")
    th = _later(lambda: ctl.request("abort", "tester"))
    with pytest.raises(Aborted) as exc:
        ctl.review_plan(sup, {"version": 1, "actions": [{"atom": "x"}]})
    th.join()
    assert exc.value.stop == "aborted" and "tester" in exc.value.message
    assert injected == ["slip"] and sup.log.events("control")[0]["detail"] == "slip done"
    ctl.cycle(sup)  # the supervisor stops the arms after the abort: no second raise
    with pytest.raises(ValueError):
        ctl.request("dance", "tester")


def test_outer_time_maps_world_time_to_the_supervisors_across_holds():
    clock = PausableClock(_Inner())
    for _ in range(10):  # 0.05 s run
        clock.step()
    for _ in range(20):  # 0.1 s held
        clock.hold()
    for _ in range(10):  # 0.05 s run
        clock.step()
    for _ in range(4):  # 0.02 s held
        clock.hold()
    dt = clock.dt
    # each world time, by counting: the supervisor's time is the world's less the held time
    # before it; inside a hold it stands at the hold's start
    expect = {0.0: 0.0, 0.03: 0.03, 0.05: 0.05, 0.08: 0.05, 0.15: 0.05, 0.17: 0.07, 0.2: 0.1, 0.21: 0.1}
    for world_t, sup_t in expect.items():
        assert clock.outer_time(world_t) == pytest.approx(sup_t, abs=1e-12), world_t
    assert clock.time == pytest.approx(clock.outer_time(clock.inner.time)) == pytest.approx(44 * dt - 24 * dt)

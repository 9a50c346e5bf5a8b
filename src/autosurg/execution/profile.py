"""Where the simulated time of an episode went, from its action records.

:func:`time_profile` sums the planned actions' durations by kind (``move_ring``, ``grasp``,
...; in parallel mode the sums of the two arms exceed the task time), the time some planned
action was under way (``acting_s``, the union of their intervals, hand-over approaches
included), the rest (``idle_s``: the first frames, settling and planning between plans,
recoveries after failures, the final check), the time both arms had a planned action at once,
and the released arms' returns home (``retreat_s``) with the part that overlapped the other
arm's actions (``retreat_overlap_s``).
"""

from __future__ import annotations

from typing import Any

from .records import ActionRecord, Outcome

#: Task time per ring of Berkeley's autonomous peg transfer with hand-over on a dVRK
#: (8.1 s at 94.1 % success, DESIGN.md) and issue 12's target for ours at ``dvrk``: 8 s.
TARGET_PER_RING_S = 8.0


def action_kind(atom: str) -> str:
    """``move_ring``, ``move_peg``, ``move_center``, ``grasp``, ``extract`` or ``release``."""
    if atom.startswith("move("):
        return "move_" + atom[5:-1].split(",")[1]
    return atom.split("(", 1)[0]


def rings_moved(outcome: Any) -> list[str]:
    """Colours of the rings the arms moved, sorted: those some arm grasped (a grasp action
    that ended done) and those an arm held when the first plan was made and released."""
    moved = {
        a.atom[:-1].split(",")[2]
        for a in outcome.actions
        if a.atom.startswith("grasp(") and a.status == "done" and not a.helper
    }
    released = {a.arm for a in outcome.actions if a.atom.startswith("release(") and a.status == "done"}
    for fact in outcome.plans[0]["facts"] if outcome.plans else []:
        if fact.startswith("in_hand("):
            arm, _, colour = fact[len("in_hand(") : -1].split(",")
            if arm in released:
                moved.add(colour)
    return sorted(moved)


def _union(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for s, e in sorted(intervals):
        if out and s <= out[-1][1]:
            out[-1][1] = max(out[-1][1], e)
        else:
            out.append([s, e])
    return [(s, e) for s, e in out]


def _length(intervals: list[tuple[float, float]]) -> float:
    return sum(e - s for s, e in intervals)


def _intersect(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> list[tuple[float, float]]:
    return [(max(s, s2), min(e, e2)) for s, e in a for s2, e2 in b if min(e, e2) > max(s, s2)]


def _intervals(records: list[ActionRecord], t_end: float) -> list[tuple[float, float]]:
    return [(r.t0, r.t1 if r.t1 == r.t1 else t_end) for r in records]


def time_profile(outcome: Outcome, t_start: float | None = None) -> dict:
    """The simulated time of an episode's task (module docstring), seconds rounded to 1 ms;
    the task starts at ``t_start`` (default the outcome's, after the calibration at start,
    whose time is ``startup_s``)."""
    t_start = outcome.t_start if t_start is None else t_start
    t_end = t_start + outcome.task_time
    planned = [a for a in outcome.actions if not a.helper]
    by_kind: dict[str, float] = {}
    for a in planned:
        by_kind[action_kind(a.atom)] = by_kind.get(action_kind(a.atom), 0.0) + (a.t1 - a.t0 if a.t1 == a.t1 else 0.0)
    acting = _union(_intervals(list(outcome.actions), t_end))
    arms = sorted({a.arm for a in outcome.actions})
    per_arm = {arm: _union(_intervals([a for a in outcome.actions if a.arm == arm], t_end)) for arm in arms}
    both = _intersect(*per_arm.values()) if len(per_arm) == 2 else []
    retreats = list(outcome.retreats)
    overlap = 0.0
    for r in retreats:
        others = [iv for arm, ivs in per_arm.items() if arm != r.arm for iv in ivs]
        overlap += _length(_intersect(_intervals([r], t_end), others))
    return {
        "task_s": round(outcome.task_time, 3),
        "actions_s": {k: round(v, 3) for k, v in sorted(by_kind.items())},
        "acting_s": round(_length(acting), 3),
        "idle_s": round(outcome.task_time - _length(acting), 3),
        "both_arms_acting_s": round(_length(both), 3),
        "retreat_s": round(_length(_intervals(retreats, t_end)), 3),
        "retreat_overlap_s": round(overlap, 3),
        "startup_s": round(outcome.startup_s, 3),
    }


__all__ = ["TARGET_PER_RING_S", "action_kind", "rings_moved", "time_profile"]

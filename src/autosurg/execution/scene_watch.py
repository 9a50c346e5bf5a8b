"""Situation awareness while acting: rings that appear and goals that change mid-plan.

The paper's SA watches the scene during execution, not only between plans. Each processed
frame, :class:`SceneWatch` compares what SA believes with what it believed when the plan was
made:

* a ring **appears**: visible now, neither known (seen or held) when the plan was made nor
  since (someone put it on the board, or it came out from under an arm);
* a ring's **goal changes**: a ring the plan has not touched yet (no action of the plan
  naming it has started, no arm has held it since the plan was made) is on another peg than when the plan was made
  (someone moved it).

A change counts after :data:`CONFIRM_FRAMES` consecutive frames show it, so a single false
sighting does not stop a plan. The decision (:class:`SceneChange`) is to finish the actions
under way and re-plan at once: the running actions do not involve the ring that changed
(those that do are watched by their own failure checks), so stopping them would only waste
the motion done; no new action of the old plan starts.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from autosurg.world import RING_COLOURS

#: Consecutive processed frames that must show a change before the plan is stopped.
CONFIRM_FRAMES = 2


@dataclass(frozen=True)
class SceneChange:
    """A change in the scene that ends the current plan early: ``kind`` is ``ring_appeared``
    or ``goal_changed``; ``message`` says what SA saw, ``decision`` what the supervisor does."""

    kind: str
    ring: str
    time: float
    first_seen: float
    message: str
    decision: str

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "ring": self.ring,
            "time": round(self.time, 4),
            "first_seen": round(self.first_seen, 4),
            "message": self.message,
            "decision": self.decision,
        }


@dataclass
class SceneWatch:
    """What SA believed when the plan was made, and the changes seen since.

    Parameters
    ----------
    known : rings SA knew (seen or held) when the plan was made
    pegs : ring -> the peg it was on then (None: not on a peg)
    """

    known: set[str]
    pegs: dict[str, str | None]
    #: rings an arm held when the plan was made or since: the plan moves them
    handled: set[str] = field(default_factory=set)
    _streak: dict[tuple[str, str], tuple[int, float]] = field(default_factory=dict)

    @classmethod
    def of(cls, sa: Any) -> SceneWatch:
        """The watch for a plan made now from Situation ``sa``."""
        known = set(sa.known_rings())
        return cls(known, {c: sa.ring_peg(c) for c in known}, {c for c in known if sa.holder(c) is not None})

    def update(self, sa: Any, t: float, touched: Iterable[str]) -> SceneChange | None:
        """A processed frame: the first confirmed change, or None.

        ``touched`` are the rings named by actions of the plan that have started.
        """
        touched = set(touched)
        seen: set[tuple[str, str]] = set()
        for c in RING_COLOURS:
            if sa.holder(c) is not None:
                self.known.add(c)  # held rings are the plan's own business
                self.handled.add(c)
                continue
            if not sa.visible(c):
                continue
            if c not in self.known:
                seen.add((c, "ring_appeared"))
            elif c not in touched and c not in self.handled and sa.ring_peg(c) != self.pegs.get(c):
                seen.add((c, "goal_changed"))
        self._streak = {k: (self._streak.get(k, (0, t))[0] + 1, self._streak.get(k, (0, t))[1]) for k in seen}
        for (c, kind), (n, t0) in sorted(self._streak.items()):
            if n >= CONFIRM_FRAMES:
                return self._change(sa, c, kind, t, t0)
        return None

    def _change(self, sa: Any, ring: str, kind: str, t: float, t0: float) -> SceneChange:
        where = sa.ring_peg(ring)
        place = f"on the {where} peg" if where else "off the pegs"
        if kind == "ring_appeared":
            message = f"the {ring} ring appeared {place} (seen in {CONFIRM_FRAMES} frames since t = {t0:.2f} s)"
        else:
            was = self.pegs.get(ring)
            message = (
                f"the {ring} ring, {f'on the {was} peg' if was else 'off the pegs'} when the plan was made, "
                f"is now {place} (seen in {CONFIRM_FRAMES} frames since t = {t0:.2f} s)"
            )
        decision = (
            "no action under way involves it: the running actions finish, no further action of this plan "
            "starts, and the supervisor re-plans from the scene as it is"
        )
        return SceneChange(kind, ring, t, t0, message, decision)


__all__ = ["CONFIRM_FRAMES", "SceneChange", "SceneWatch"]

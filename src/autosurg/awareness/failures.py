"""Failure checks per action, after the paper's SA Algorithm, plus grasp failure.

=============== ======================================================================
action          fails when
=============== ======================================================================
move to ring    the ring is not retrieved for longer than ``lost_after`` (it may move:
                the motion follows it; it fails only when it is no longer reachable)
move to peg     the ring has fallen (left the jaws), or the peg became occupied
move to centre  the ring has fallen
grasp           the jaw closed without holding the ring
extract         the ring has fallen
release         (after a placement) the ring is not on the peg once it settled
=============== ======================================================================

Each check returns a :class:`Failure` with a sentence for the human supervisor, or None.
"""

from __future__ import annotations

from dataclasses import dataclass

from .geometry import ring_on_peg
from .situation import Situation

#: A ring approached but not retrieved for this long is lost (s).
LOST_AFTER = 0.6


@dataclass(frozen=True)
class Failure:
    """A failed action: ``kind`` (ring_not_retrieved, ring_unreachable, ring_fallen,
    peg_occupied, grasp_failed, placement_missed), the action atom, a sentence, the time."""

    kind: str
    action: str
    message: str
    time: float

    def to_json(self) -> dict:
        return {"kind": self.kind, "action": self.action, "message": self.message, "time": round(self.time, 4)}


def check_move_ring(sa: Situation, atom: str, arm: str, ring: str, lost_after: float = LOST_AFTER,
                    planned_peg: str | None = None) -> Failure | None:
    """``move(arm,ring,C)``: ring not retrieved, or (after it moved) no longer reachable, or
    it moved on or off a peg (``planned_peg``: where the plan had it), which changes the
    actions it needs (an extraction)."""
    if sa.holder(ring) is not None and sa.holder(ring) != arm:
        return None  # the free arm of a hand-over approaches a held ring
    if sa.unseen_for(ring) > lost_after:
        return Failure("ring_not_retrieved", atom, f"the {ring} ring has not been retrieved for {sa.unseen_for(ring):.1f} s.", sa.time)
    if ring in sa.rings and not sa.ring_reachable(arm, ring):
        return Failure("ring_unreachable", atom, f"the {ring} ring moved out of {arm}'s reach.", sa.time)
    if ring in sa.rings and sa.visible(ring):
        now = ring_on_peg(sa.rings[ring].centre, sa.pegs)
        if now != planned_peg:
            where = f"onto the {now} peg" if now else f"off the {planned_peg} peg"
            return Failure("ring_moved", atom, f"the {ring} ring was moved {where} while {arm} approached it.", sa.time)
    return None


def check_carry(sa: Situation, atom: str, arm: str, ring: str) -> Failure | None:
    """``move(arm,center)``, ``extract``: the ring must stay in ``arm``'s jaws."""
    if sa.held.get(arm) != ring:
        return Failure("ring_fallen", atom, f"the {ring} ring fell from {arm}.", sa.time)
    return None


def check_move_peg(sa: Situation, atom: str, arm: str, ring: str, peg: str) -> Failure | None:
    """``move(arm,peg,P)``: ring fallen, or peg occupied by another ring."""
    fallen = check_carry(sa, atom, arm, ring)
    if fallen is not None:
        return fallen
    other = sa.peg_occupant(peg, exclude=ring)
    if other is not None:
        return Failure("peg_occupied", atom, f"the {peg} peg is now occupied by the {other} ring.", sa.time)
    return None


def check_grasp(sa: Situation, atom: str, arm: str, ring: str, held: bool) -> Failure | None:
    """``grasp(arm,ring,C)`` after the jaw stopped: ``held`` says whether SA took the hold."""
    if not held:
        r = sa.arms.get(arm)
        jaw = f" (jaw at {r.jaw * 57.2958:.1f} deg)" if r is not None else ""
        return Failure("grasp_failed", atom, f"{arm} closed its jaw but did not grasp the {ring} ring{jaw}.", sa.time)
    return None


def check_placement(sa: Situation, atom: str, ring: str, peg: str) -> Failure | None:
    """After ``release`` over a peg, once the ring settled: is it on that peg?"""
    s = sa.rings.get(ring)
    if s is None or not sa.visible(ring):
        return Failure("placement_missed", atom, f"the {ring} ring is not seen after the release over the {peg} peg.", sa.time)
    on = ring_on_peg(s.centre, sa.pegs)
    if on != peg:
        where = f"on the {on} peg" if on else "on the board"
        return Failure("placement_missed", atom, f"the {ring} ring landed {where}, not on the {peg} peg.", sa.time)
    return None


__all__ = ["Failure", "LOST_AFTER", "check_carry", "check_grasp", "check_move_peg", "check_move_ring", "check_placement"]

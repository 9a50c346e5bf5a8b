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

Thresholds and the noise they must tolerate (issue 12). Noise figures: jaw-angle reading
sigma 0.5 deg (``dvrk``) / 1 deg (``harsh``) (``kinematics.jaw_noise_deg``); depth RMS at the
working distance (0.16-0.30 m) 0.19-0.68 mm (``dvrk``) and 0.29-1.0 mm (``harsh``), i.e.
``rms_factor`` x Intel's z^2 s / (f B) with the D435 of :mod:`autosurg.interfaces.d435`
(f = 427 px, B = 50 mm, s = 0.08); measured ring-centre jitter between frames of a static
scene (10 frames, scenario c, per axis, true camera pose): 0.03-0.12 mm (``dvrk``),
0.05-0.22 mm (``harsh``), the torus fit averaging the depth noise over a few hundred points;
static tip error 1-3 mm (``dvrk``), 3-5 mm (``harsh``); hand-eye calibration 1.7-2.5 mm
(``dvrk``), 4.1 mm (``harsh``).

============================ ========== ==================================================
threshold                    value      derivation (kept unless it says otherwise)
============================ ========== ==================================================
``HOLD_ANGLE`` (grasp        8.35 deg   half the jaw angle on the tube at the jaw ends
failed / in hand)                       (``JAW_CONTACT_ANGLE`` 16.7 deg; a tube deeper in the
                                        jaws reads more); closed on nothing it reads ~0. The
                                        margin to both is 8.4 deg = 17 sigma (``dvrk``),
                                        8 sigma (``harsh``): no change
``FOLLOW_TOLERANCE`` (ring   6 mm       a held ring is seen where the grasp puts it to within
fallen from the jaws)                   the change of the tip error over the carry (at most
                                        the 1.4 mm spread of ``dvrk``'s static error, 1.2 mm
                                        in ``harsh``) + backlash (0.2 mm) + the jaws hiding
                                        part of the ring (~1 mm of centre error); a fallen
                                        ring lies >= 10 mm below: no change
``GRASP_REACH`` (which ring  4 mm       the measured tip against the seen core circle: tip
the jaw closed on)                      error and calibration error add up (``dvrk``
                                        sqrt(3^2 + 2.5^2) = 3.9 mm); corrected grasps take
                                        the tool offset the camera saw (``mark_grasp``'s
                                        ``tip_offset``), leaving < 1 mm. Two rings' core
                                        circles lie >= 5 mm apart, so it cannot grow past
                                        that; ``harsh`` without a seen offset (6.4 mm) is
                                        out of its range: kept, a known limit
``ON_PEG_RADIUS`` (ring      7 mm       R: halfway between the farthest a threaded ring's
moved on/off a peg)                     centre lies from the axis (R - r - peg radius,
                                        3.5 mm) and the nearest a ring lying beside the peg
                                        can (R + r + peg radius, 10.5 mm), nothing possible
                                        between. Was 4 mm (3.5 mm + 0.5 mm slack): ``harsh``
                                        rings on grey pegs were seen 4-5 mm from the sensed
                                        axis (ring and peg estimates err apart: the peg
                                        comes from the colour image, the ring from the
                                        cloud), so every re-plan saw the ring off the peg
                                        and every approach saw it "moved onto" it, until
                                        the re-plans ran out. Now 3.5 mm either way
settling (supervisor)        1.0 mm     consecutive frames of a ring at rest differ by the
                                        jitter times sqrt(2) per axis; 4 sigma of the norm of
                                        that 3-D difference is 0.6 mm (``dvrk``), 1.0 mm
                                        (``harsh``; measured up to 0.76 mm): was 0.5 mm,
                                        which ``harsh`` frames fail, raised to 1.0 mm
                                        (a ring moving faster than 10 mm/s still differs)
``LOST_AFTER``               0.6 s      a time, not a noise: a few dropped frames (30 Hz)
============================ ========== ==================================================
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


def check_move_ring(
    sa: Situation, atom: str, arm: str, ring: str, lost_after: float = LOST_AFTER, planned_peg: str | None = None
) -> Failure | None:
    """``move(arm,ring,C)``: ring not retrieved, or (after it moved) no longer reachable, or
    it moved on or off a peg (``planned_peg``: where the plan had it), which changes the
    actions it needs (an extraction)."""
    if sa.holder(ring) is not None and sa.holder(ring) != arm:
        return None  # the free arm of a hand-over approaches a held ring
    if sa.unseen_for(ring) > lost_after:
        return Failure(
            "ring_not_retrieved",
            atom,
            f"the {ring} ring has not been retrieved for {sa.unseen_for(ring):.1f} s.",
            sa.time,
        )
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
        return Failure(
            "placement_missed", atom, f"the {ring} ring is not seen after the release over the {peg} peg.", sa.time
        )
    on = ring_on_peg(s.centre, sa.pegs)
    if on != peg:
        where = f"on the {on} peg" if on else "on the board"
        return Failure("placement_missed", atom, f"the {ring} ring landed {where}, not on the {peg} peg.", sa.time)
    return None


__all__ = [
    "Failure",
    "LOST_AFTER",
    "check_carry",
    "check_grasp",
    "check_move_peg",
    "check_move_ring",
    "check_placement",
]

"""The situation: sensed facts from ring observations and arm kinematics (the paper's SA).

:class:`Situation` keeps what the robot believes about the scene between camera frames:

* each ring's last sighting (centre, normal, observed points, time) — perception output,
  passed in as plain arrays, so SA never depends on how the rings were found;
* each arm's tool-tip pose, measured jaw angle and last jaw command;
* which arm holds which ring, and the held ring's frame in the tool frame (``T_tip_ring``)
  measured at the grasp. A ring is in hand while the jaw, commanded closed, stays open at
  about the tube's width (:data:`JAW_CONTACT_ANGLE`; closed on nothing it reaches ~0) and
  the ring, when seen, moves with the tool (its centre within :data:`FOLLOW_TOLERANCE` of
  where the grasp says it must be).

Facts (the paper's vocabulary, DESIGN.md):

* ``reachable(A,ring,C)`` and ``reachable(A,peg,P)``: the object lies in the arm's
  reachability region (the paper's Fig. 1: the half of the board the arm serves; both arms
  within the centre-line margin and near the hand-over point) **and**, when a reach check
  (the arm's inverse kinematics) is given, the arm reaches the actual target within its
  joint limits: one of :data:`REACH_SAMPLES` grasp poses around the ring's core circle (for
  a ring on a peg, together with the extraction lift of the same grasp), or one of
  :data:`REACH_SAMPLES` placing holds above the peg (a flat ring centred
  ``PLACE_CLEARANCE`` above the top, the tool down at its core circle). The region is the
  paper's definition of reachability, not a shortcut for the kinematics: with our layout
  each simulated PSM reaches the whole board by IK (``autosurg.sim.layout``), so the region
  alone decides which arm serves what, and IK removes what lies in the region but out of
  the arm's reach (another layout, a real robot). IK results are cached: per ring until it
  moved ``REACH_RECHECK`` or turned, per peg for the episode (pegs are static);
* ``reachable`` is never given for a peg perception did not find (``pegs`` holds only the
  pegs it found; :attr:`Situation.pegs_not_seen` names the others): the planner then treats
  such a peg as unavailable rather than trusting the scenario layout;
* ``on(ring,C,peg,P)``: a ring not held sits on P when its centre is within
  :data:`.geometry.ON_PEG_RADIUS` of P's axis (halfway between where a threaded ring's centre
  can lie and where a ring beside the peg can: the simulator's ground truth uses the hole
  clearance itself, which sensed centres err past) and below P's top
  (:func:`.geometry.ring_on_peg`); a held ring keeps ``on`` while P still threads it, i.e. until its
  lowest point rises above P's top (:func:`.geometry.ring_threaded`), which the extraction
  lift achieves; so a re-plan between grasp and extraction still plans the extraction;
* ``in_hand`` and ``closed_gripper`` from the jaws; ``distance(A,ring,C,mm)`` tool tip to
  ring centre in integer millimetres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from autosurg.world import ARMS, RING_COLOURS, SensedFacts
from autosurg.world.scene import HANDOVER_POINT, PEG_HEIGHT, RING_MAJOR_RADIUS

from .geometry import JAW_CONTACT_ANGLE, core_circle_distance, grasp_transform, ring_on_peg, ring_threaded
from .scenario_facts import arms_serving
from .targets import PLACE_CLEARANCE, extraction_target

#: A held ring seen farther than this from where the grasp puts it has left the jaws (m).
FOLLOW_TOLERANCE = 0.006
#: A jaw commanded closed and measured above this angle holds something (rad).
HOLD_ANGLE = 0.5 * JAW_CONTACT_ANGLE
#: A grasp takes a ring whose core circle passes within this of the tool tip (m).
GRASP_REACH = 0.004
#: A ring whose centre is this close to the hand-over point is reachable by both arms (m).
HANDOVER_RADIUS = 0.012
#: A ring's reachability is checked again when it moved this much (m).
REACH_RECHECK = 0.001
#: Reach-check angles sampled around a ring's core circle and around a peg's placing hold.
REACH_SAMPLES = 8
#: Upward ring normal (rings placed on a peg lie flat).
_UP = np.array([0.0, 0.0, 1.0])
_UP.flags.writeable = False


@dataclass(frozen=True)
class RingSighting:
    """A ring seen by perception (world frame).

    Attributes
    ----------
    colour : ring colour
    centre : (3,) m
    normal : (3,) unit, upper side of the ring plane
    points : (N, 3) observed ring points (may be empty)
    time : s, when the frame was taken
    """

    colour: str
    centre: np.ndarray
    normal: np.ndarray
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    time: float = 0.0

    def transform(self) -> np.ndarray:
        """``T_world_ring`` (4, 4), x axis = world x projected on the ring plane."""
        from .geometry import ring_frame

        return ring_frame(self.centre, self.normal)


@dataclass
class ArmReading:
    """One arm's state as measured: ``tip`` T_world_tip (4, 4), ``jaw`` angle (rad),
    ``jaw_closed`` (last command was close)."""

    name: str
    tip: np.ndarray
    jaw: float
    jaw_closed: bool


class Situation:
    """What the supervisor believes, updated every control cycle and every camera frame.

    Parameters
    ----------
    pegs : peg name -> (x, y) world frame, the pegs perception found (never filled in from
        a scenario file)
    arm_sides : arm -> "left" (x < 0) or "right" (the reachability regions)
    reach : optional arm -> callable(T_world_tip) -> bool (inverse kinematics within the joint
        limits); without it reachability is the region only
    expected_pegs : names of the pegs the task's layout has; those missing from ``pegs`` are
        reported in :attr:`pegs_not_seen`
    """

    def __init__(
        self,
        pegs: dict[str, tuple[float, float]],
        arm_sides: dict[str, str],
        reach: dict[str, Callable[[np.ndarray], bool]] | None = None,
        expected_pegs: Iterable[str] = (),
    ) -> None:
        self.pegs = {k: (float(v[0]), float(v[1])) for k, v in pegs.items()}
        #: Pegs of the layout perception did not find: no fact names them.
        self.pegs_not_seen: list[str] = sorted(set(expected_pegs) - set(self.pegs))
        self.arm_sides = dict(arm_sides)
        self.reach = reach or {}
        self.rings: dict[str, RingSighting] = {}
        self.unseen_since: dict[str, float] = {}
        self.arms: dict[str, ArmReading] = {}
        self.held: dict[str, str] = {}  # arm -> ring
        self.T_tip_ring: dict[str, np.ndarray] = {}
        self.time = 0.0
        self.frame_time = -math.inf
        self._reach_cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, bool]] = {}
        self._peg_reach_cache: dict[tuple[str, str], bool] = {}

    # ------------------------------------------------------------------ updates
    def update_arm(self, reading: ArmReading, time: float) -> None:
        """A new arm measurement; drops a hold when the jaw closed on nothing or opened."""
        self.arms[reading.name] = reading
        self.time = time
        ring = self.held.get(reading.name)
        if ring is not None and (not reading.jaw_closed or reading.jaw < HOLD_ANGLE):
            self._drop(reading.name)

    def update_rings(self, sightings: dict[str, RingSighting | None], time: float) -> list[str]:
        """A processed camera frame: ``colour -> sighting`` or None when not retrieved.

        Returns the colours of held rings seen away from the tool (they left the jaws).
        """
        self.frame_time = time
        lost = []
        for colour, s in sightings.items():
            if s is None:
                self.unseen_since.setdefault(colour, time)
                continue
            self.unseen_since.pop(colour, None)
            holder = self.holder(colour)
            if holder is not None:
                predicted = self.predicted_ring(holder)
                if predicted is not None and np.linalg.norm(predicted[:3, 3] - s.centre) > FOLLOW_TOLERANCE:
                    lost.append(colour)
                    self._drop(holder)
            self.rings[colour] = s
        return lost

    def mark_grasp(self, arm: str, ring: str, tip_offset: np.ndarray | None = None) -> bool:
        """After a close: True and the hold recorded when the jaw stopped on the tube.

        ``T_tip_ring`` comes from the ring's last sighting and the tool pose now.
        ``tip_offset`` (3,), world frame: where the camera saw the tool relative to where the
        arm believes it is (a grasp corrected by it was commanded that far off the ring);
        the tip is taken that far from the measured one for the reach test.
        """
        r = self.arms.get(arm)
        s = self.rings.get(ring)
        if r is None or not r.jaw_closed or r.jaw < HOLD_ANGLE:
            return False
        if s is None:
            T_ring = np.eye(4)
            T_ring[:3, 3] = r.tip[:3, 3] - RING_MAJOR_RADIUS * r.tip[:3, 1]
        elif (
            core_circle_distance(
                r.tip[:3, 3] + (0.0 if tip_offset is None else np.asarray(tip_offset)), s.centre, s.normal
            )
            > GRASP_REACH
        ):
            return False
        else:
            T_ring = s.transform()
        self.held[arm] = ring
        self.T_tip_ring[arm] = np.linalg.inv(r.tip) @ T_ring
        return True

    def mark_hold(self, arm: str, ring: str) -> None:
        """Record that ``arm`` holds ``ring`` (its closed jaw at the hold angle and the ring
        seen at it), ``T_tip_ring`` from the ring's last sighting and the tool pose now:
        for a ring found in hand rather than grasped (no core-circle test)."""
        r, s = self.arms[arm], self.rings[ring]
        self.held[arm] = ring
        self.T_tip_ring[arm] = np.linalg.inv(r.tip) @ s.transform()

    def hand_over(self, giver: str, taker: str) -> None:
        """The taker's grasp of the giver's ring: the ring frame is where the giver holds it."""
        ring = self.held.get(giver)
        if ring is None or taker not in self.arms:
            return
        T_ring = self.predicted_ring(giver)
        self.held[taker] = ring
        self.T_tip_ring[taker] = np.linalg.inv(self.arms[taker].tip) @ T_ring

    def mark_release(self, arm: str) -> None:
        """The arm opened its jaw."""
        self._drop(arm)

    def _drop(self, arm: str) -> None:
        self.held.pop(arm, None)
        self.T_tip_ring.pop(arm, None)

    # ------------------------------------------------------------------ queries
    def holder(self, ring: str) -> str | None:
        """The arm believed to hold ``ring`` (the latest taker during a hand-over)."""
        arms = [a for a, r in self.held.items() if r == ring]
        return arms[-1] if arms else None

    def predicted_ring(self, arm: str) -> np.ndarray | None:
        """``T_world_ring`` of the ring ``arm`` holds, from the tool pose and the grasp."""
        if arm not in self.held or arm not in self.arms:
            return None
        return self.arms[arm].tip @ self.T_tip_ring[arm]

    def ring_transform(self, ring: str) -> np.ndarray | None:
        """Best estimate of ``T_world_ring``: the holder's prediction, else the last sighting."""
        holder = self.holder(ring)
        if holder is not None:
            return self.predicted_ring(holder)
        s = self.rings.get(ring)
        return None if s is None else s.transform()

    def visible(self, ring: str) -> bool:
        """Seen in the last processed frame."""
        return ring in self.rings and ring not in self.unseen_since

    def unseen_for(self, ring: str) -> float:
        """Seconds since the first frame that missed the ring (0 when seen in the last frame),
        on the situation's clock: frames lost since then leave the ring not retrieved, they
        do not stop the count (a ring pushed out of sight during a frame dropout would
        otherwise be approached and grasped where it was last seen)."""
        t0 = self.unseen_since.get(ring)
        return 0.0 if t0 is None else max(max(self.time, self.frame_time) - t0, 0.0)

    def known_rings(self) -> list[str]:
        """Rings part of the task: held, or seen in the last frame."""
        return [c for c in RING_COLOURS if self.holder(c) is not None or self.visible(c)]

    def ring_peg(self, ring: str) -> str | None:
        """The peg ``ring`` is on: :func:`.geometry.ring_on_peg` of its sighting when nobody
        holds it, :func:`.geometry.ring_threaded` of its predicted pose when held."""
        T = self.ring_transform(ring)
        if T is None:
            return None
        if self.holder(ring) is not None:
            return ring_threaded(T[:3, 3], T[:3, 2], self.pegs)
        return ring_on_peg(T[:3, 3], self.pegs)

    def peg_occupant(self, peg: str, exclude: str | None = None) -> str | None:
        """A known ring (other than ``exclude``) on ``peg``: a visible ring sitting on it or a
        held ring it still threads."""
        for c in self.known_rings():
            if c != exclude and self.ring_peg(c) == peg:
                return c
        return None

    def arms_serving(self, x: float) -> list[str]:
        """Arms serving a board point at ``x`` (both within the centre-line margin)."""
        return arms_serving(self.arm_sides, x)

    def in_region(self, arm: str, xyz: np.ndarray) -> bool:
        """The point lies in ``arm``'s reachability region: its half of the board (both arms
        within the centre-line margin) or near the hand-over point."""
        if float(np.linalg.norm(np.asarray(xyz, float) - np.asarray(HANDOVER_POINT))) < HANDOVER_RADIUS:
            return True
        return arm in self.arms_serving(float(xyz[0]))

    def ring_reachable(self, arm: str, ring: str) -> bool:
        """Region, then (with a reach check) one grasp pose, and for a ring on a peg the
        extraction lift of the same grasp, within the arm's joint limits."""
        T = self.ring_transform(ring)
        if T is None or not self.in_region(arm, T[:3, 3]):
            return False
        check = self.reach.get(arm)
        if check is None or self.holder(ring) is not None:
            return True
        # inverse kinematics is costly: check again only when the ring moved or turned
        cached = self._reach_cache.get((arm, ring))
        if (
            cached is not None
            and np.linalg.norm(cached[0] - T[:3, 3]) < REACH_RECHECK
            and float(cached[1] @ T[:3, 2]) > 0.999
        ):
            return cached[2]
        on_peg = ring_on_peg(T[:3, 3], self.pegs) is not None

        def grasp_ok(angle: float) -> bool:
            G = grasp_transform(T[:3, 3], T[:3, 2], angle)
            return check(G) and (not on_peg or check(extraction_target(G, np.linalg.inv(G) @ T)))

        ok = any(grasp_ok(2 * math.pi * k / REACH_SAMPLES) for k in range(REACH_SAMPLES))
        self._reach_cache[(arm, ring)] = (T[:3, 3].copy(), T[:3, 2].copy(), ok)
        return ok

    def peg_reachable(self, arm: str, peg: str) -> bool:
        """A peg perception found, in the arm's region, with (given a reach check) one placing
        hold within the joint limits: the tool at the core circle of a flat ring centred
        ``PLACE_CLEARANCE`` above the peg top (the target of :func:`.targets.peg_target`)."""
        xy = self.pegs.get(peg)
        if xy is None:
            return False
        centre = np.array([xy[0], xy[1], PEG_HEIGHT + PLACE_CLEARANCE])
        if not self.in_region(arm, centre):
            return False
        check = self.reach.get(arm)
        if check is None:
            return True
        key = (arm, peg)
        if key not in self._peg_reach_cache:
            self._peg_reach_cache[key] = any(
                check(grasp_transform(centre, _UP, 2 * math.pi * k / REACH_SAMPLES)) for k in range(REACH_SAMPLES)
            )
        return self._peg_reach_cache[key]

    def facts(self) -> SensedFacts:
        """The sensed facts now (validated: raises InconsistentFactsError, e.g. for two rings
        seen on one peg)."""
        rr: set[tuple[str, str]] = set()
        rp: set[tuple[str, str]] = set()
        cg: set[str] = set()
        on: list[tuple[str, str]] = []
        ih: list[tuple[str, str]] = []
        dist: list[tuple[str, str, int]] = []
        for peg in self.pegs:
            rp.update((a, peg) for a in ARMS if self.peg_reachable(a, peg))
        for ring in self.known_rings():
            T = self.ring_transform(ring)
            # a known ring is held (a hold is only recorded for an arm with a reading, so it has
            # a prediction) or was seen in the last frame (so it has a sighting)
            assert T is not None
            holder = self.holder(ring)
            if holder is not None:
                ih.append((holder, ring))
            on_peg = self.ring_peg(ring)
            if on_peg is not None:
                on.append((ring, on_peg))
            for arm in ARMS:
                if self.ring_reachable(arm, ring):
                    rr.add((arm, ring))
                if arm in self.arms:
                    dist.append((arm, ring, int(round(1000 * np.linalg.norm(self.arms[arm].tip[:3, 3] - T[:3, 3])))))
        for arm, r in self.arms.items():
            if r.jaw_closed:
                cg.add(arm)
        return SensedFacts(
            frozenset(rr), frozenset(rp), tuple(on), tuple(ih), frozenset(cg), tuple(sorted(dist))
        ).validate()

    def add_pegs(self, pegs: dict[str, tuple[float, float]]) -> list[str]:
        """Pegs found on a later frame (name -> (x, y), world, m): known from now on, no longer
        in :attr:`pegs_not_seen`. Returns the names added."""
        added = sorted(p for p in pegs if p not in self.pegs)
        for p in added:
            self.pegs[p] = (float(pegs[p][0]), float(pegs[p][1]))
        self.pegs_not_seen = [p for p in self.pegs_not_seen if p not in self.pegs]
        return added

    def describe(self) -> dict:
        """A JSON-ready summary for the episode log: rings, holds, ages of sightings."""
        rings = {}
        for c in RING_COLOURS:
            T = self.ring_transform(c)
            if T is None:
                continue
            rings[c] = {
                "centre_mm": [round(float(v) * 1000, 2) for v in T[:3, 3]],
                "seen": self.visible(c),
                "holder": self.holder(c),
                "unseen_s": round(self.unseen_for(c), 3),
                "lifted": bool(T[2, 3] > PEG_HEIGHT),
            }
        return {"rings": rings, "held": dict(self.held), "pegs_not_seen": list(self.pegs_not_seen)}


__all__ = ["ArmReading", "FOLLOW_TOLERANCE", "GRASP_REACH", "HOLD_ANGLE", "RingSighting", "Situation"]

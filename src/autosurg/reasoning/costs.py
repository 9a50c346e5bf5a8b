"""The fewest actions and steps each ring still needs, from a state of the reference model.

For one ring, whatever the other rings do, :func:`routes` lists the ways to bring it home
(on its own peg, released) as :class:`Route` records: the ring's actions per arm, the fewest
steps they take with both arms working, and whether they include a hand-over. The list must be
complete (a route at least as cheap as any way the domain allows, per arm and in steps): the
minima over it are then lower bounds. A ring's actions are the moves to it, its grasps,
extraction, and the moves and releases of an arm holding it; every action is an action of at
most one ring, and no action of another ring does one of this ring's for it (the only move that
brings an arm to a ring it did not approach is a hand-over of that ring).

Routes (X holds or picks the ring, Y is the other arm):

* placing a ring X holds alone, off any peg: release at once if X is at the ring's peg (1);
  move to the peg and release when X reaches it (2); else a hand-over, move(X,center),
  grasp(Y), release(X), move(Y,peg), release(Y) (5, serial: the receiver idles during the
  approach, the giver cannot let go before the receiver holds, nor the receiver move before the
  giver let go), 4 when the hand-over approach is done (X at the centre, Y at the ring). Parking
  the ring on a peg both arms reach costs 7 and never fewer actions of either arm than these.
  The receiver's gripper may need opening first: not counted (admissible).
* a free ring: a picker (an arm at the ring, or reaching it) approaches (unless at it), grasps,
  extracts it when it sits on a peg, and places it as above.
* a ring sitting on a peg it has not been moved from, reached (as sensed) by X only while Y
  reaches its peg: X may grasp it and let go in place (it is then "moved", so Y reaches it where
  its peg is) and Y take it from there; X's next move away overlaps Y's approach.
* a ring X holds on a peg: on its own peg, release (1); else extract and place, or let go in
  place (the ring stays on its peg) while Y, when it reaches the ring, takes it: Y approaches
  (unless at it) and grasps, X's release falls in the same steps, Y extracts and places it.
* a ring both arms hold: on its own peg, both release in one step; on another peg, one
  extracts while the other lets go, the keeper places it; off any peg (a hand-over), one lets
  go and the keeper places it.

Impossible: no route (no arm can bring the ring to its peg).
"""

from __future__ import annotations

from dataclasses import dataclass

from autosurg.world import ARMS

from .model import Problem, State


@dataclass(frozen=True)
class Route:
    """One way to bring a ring home.

    Attributes
    ----------
    work : the ring's actions by psm1 and by psm2
    steps : fewest steps these take, the two arms working in parallel
    giver : the arm that hands the ring over (index), None when the route has no hand-over
    window : steps of the hand-over in which both arms are busy: 3 (approach, grasp, release),
        2 when the receiver is at the ring already; 0 without a hand-over
    """

    work: tuple[int, int]
    steps: int
    giver: int | None = None
    window: int = 0

    @property
    def actions(self) -> int:
        return self.work[0] + self.work[1]

    def after(self, arm: int, actions: int, steps: int | None = None) -> Route:
        """This route preceded by ``actions`` of ``arm`` taking ``steps`` (default: one each)."""
        work = list(self.work)
        work[arm] += actions
        return Route((work[0], work[1]), self.steps + (actions if steps is None else steps), self.giver, self.window)


HOME = Route((0, 0), 0)


def _route(arm: int, own: int, other: int, steps: int, giver: int | None = None, window: int = 0) -> Route:
    """A route of ``own`` actions by ``arm`` and ``other`` by the other arm."""
    return Route((own, other) if arm == 0 else (other, own), steps, giver, window)


def placing(problem: Problem, s: State, arm: int, ring: str, fresh: bool) -> list[Route]:
    """Routes for placing ``ring`` that ``arm`` holds alone, off any peg; with ``fresh`` the
    arm's location does not count (it is about to pick or extract the ring first)."""
    other = 1 - arm
    out = []
    if not fresh and s.loc[arm] == ("peg", ring):
        out.append(_route(arm, 1, 0, 1))
    if (ARMS[arm], ring) in problem.reach_peg:
        out.append(_route(arm, 2, 0, 2))
    if (ARMS[other], ring) in problem.reach_peg:
        out.append(_route(arm, 2, 3, 5, giver=arm, window=3))
        if not fresh and s.loc[other] == ("ring", ring):  # the receiver is at the ring already
            out.append(_route(arm, 1, 3, 4, giver=arm, window=2))
    return out


def routes(problem: Problem, s: State, ring: str) -> list[Route]:
    """Every way (up to dominated ones, see the module docstring) to bring ``ring`` home from
    ``s``; ``[HOME]`` when it is home, ``[]`` when it cannot be."""
    holders = s.holders(ring)
    peg = s.peg_of(ring)
    if not holders:
        if peg == ring:
            return [HOME]
        out = []
        pickers = [z for z in (0, 1) if s.loc[z] == ("ring", ring) or problem.reaches_ring(s, z, ring)]
        for z in pickers:
            before = (s.loc[z] != ("ring", ring)) + 1 + (peg is not None)  # approach, grasp, extract
            out += [r.after(z, before) for r in placing(problem, s, z, ring, fresh=True)]
        if peg is not None and ring not in s.moved:
            for z in pickers:
                w = 1 - z
                if w not in pickers and (ARMS[w], peg) in problem.reach_peg:
                    flip = (s.loc[z] != ("ring", ring)) + 2  # approach, grasp, let go in place
                    for r in placing(problem, s, w, ring, fresh=True):
                        taken = r.after(w, 3)  # approach, grasp, extract
                        out.append(taken.after(z, flip))
        return out
    if len(holders) == 1:
        x = holders[0]
        y = 1 - x
        if peg == ring:
            return [_route(x, 1, 0, 1)]
        if peg is None:
            return placing(problem, s, x, ring, fresh=False)
        out = [r.after(x, 1) for r in placing(problem, s, x, ring, fresh=True)]
        if s.loc[y] == ("ring", ring) or problem.reaches_ring(s, y, ring):
            approach = s.loc[y] != ("ring", ring)
            for r in placing(problem, s, y, ring, fresh=True):
                out.append(r.after(y, approach + 2).after(x, 1, steps=0))  # x's release overlaps
        return out
    if peg == ring:
        return [Route((1, 1), 1)]
    out = []
    for keeper in (0, 1):
        lets_go = 1 - keeper
        for r in placing(problem, s, keeper, ring, fresh=peg is not None):
            if peg is None:
                out.append(r.after(lets_go, 1))
            else:  # extraction and release in one step, by either arm
                out.append(r.after(keeper, 1, steps=1).after(lets_go, 1, steps=0))
                out.append(r.after(lets_go, 2))
    return out


@dataclass(frozen=True)
class RingNeed:
    """The minima over a ring's routes (None: the ring cannot be brought home).

    Attributes
    ----------
    actions : fewest actions of the ring
    steps : fewest steps, both arms working
    work : fewest actions of each arm, (psm1, psm2)
    giver : the arm every route hands the ring over from, None when some route has no hand-over
        or the routes disagree
    prefix : with a giver, the fewest steps before its hand-over (pick-up, extraction)
    window : with a giver, the fewest steps of its hand-over both arms are busy with
    """

    actions: int
    steps: int
    work: tuple[int, int]
    giver: int | None
    prefix: int = 0
    window: int = 0


def need(problem: Problem, s: State, ring: str) -> RingNeed | None:
    """The minima of :func:`routes` for ``ring`` in ``s``."""
    rs = routes(problem, s, ring)
    if not rs:
        return None
    givers = {r.giver for r in rs}
    giver = givers.pop() if len(givers) == 1 else None
    prefix = min(r.steps - r.window - PLACE_AFTER_HANDOVER for r in rs) if giver is not None else 0
    window = min(r.window for r in rs) if giver is not None else 0
    return RingNeed(
        min(r.actions for r in rs),
        min(r.steps for r in rs),
        (min(r.work[0] for r in rs), min(r.work[1] for r in rs)),
        giver,
        prefix,
        window,
    )


PLACE_AFTER_HANDOVER = 2  # the receiver's move to the peg and release


def handover_chain(problem: Problem, s: State) -> int:
    """Fewest steps left, in parallel mode, from the hand-overs no plan can avoid (0 when the
    argument does not apply).

    A ring is *forced* when every route of it hands it over from the same arm (:func:`need`:
    ``giver``). With no peg reached by both arms a ring changes hands no other way (the routes
    above list the others: letting go in place where the other arm reaches the peg). A
    hand-over occupies both arms for its window (the receiver idles during the approach, the
    giver cannot act while its ring is being grasped, the receiver cannot move while both hold
    it), so windows never overlap. Between two windows in the same direction the receiver places
    the ring it took (2 steps); when the direction changes it also picks its own ring (2 more,
    counted once). Before the first window its giver picks its ring (the fewest ``prefix``);
    after the last the receiver places it (2 steps)."""
    if any((ARMS[1 - ARMS.index(a)], p) in problem.reach_peg for a, p in problem.reach_peg):
        return 0
    forced = [n for n in (need(problem, s, r) for r in problem.goal) if n is not None and n.giver is not None]
    if not forced:
        return 0
    turn = 2 if len({n.giver for n in forced}) == 2 else 0
    return min(n.prefix for n in forced) + sum(n.window + PLACE_AFTER_HANDOVER for n in forced) + turn

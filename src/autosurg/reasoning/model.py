"""The reference model of the peg-and-ring domain: the one place its rules are written in Python.

Written from the paper's description (Ginesi et al. 2020, Sec. III-A: actions, preconditions,
effects, the three executability constraints, the goal) and the physical rules of the two-arm
scene in DESIGN.md, independently of the ASP encoding. Everything else is generated from it or
checked against it: :mod:`~autosurg.reasoning.bounds` takes its per-ring costs from
:mod:`~autosurg.reasoning.costs` (which reads these states), the tests check ``bound.lp`` against
those costs and the shipped PDDL against these rules, and ``autosurg check planner``
(:mod:`~autosurg.reasoning.differential`) checks ``domain.lp`` with its pruning rules against the
breadth-first search of :mod:`~autosurg.reasoning.search`.

Notation. Arms are indexed 0 (psm1) and 1 (psm2) inside a :class:`State`. An action is a tuple
``(kind, arm, obj)``: ``("move_ring", "psm1", "red")``, ``("move_peg", "psm1", "grey1")``,
``("move_center", "psm1", None)``, ``("grasp", "psm2", "red")``, ``("extract", "psm1", "red")``,
``("release", "psm1", None)``; :func:`atom` spells it as the paper does (``move(psm1,ring,red)``).
A step is the tuple of actions taken at one time step (one in sequential mode, at most one per
arm in parallel mode); effects are computed from the state before the step.

The rules (our choices, where the paper leaves one open, are marked *choice*):

* ``move(A,ring,C)`` needs ``reachable(A,ring,C)``: as sensed while the ring has not been moved;
  once moved, a ring is on a peg or in a hand, and reachable where its peg is reachable (a ring
  in a hand is reached only through a hand-over). *choice*
* ``move(A,peg,P)`` needs ``reachable(A,peg,P)``; ``move(A,center)`` needs a ring in A's hand and
  also brings the other arm, which must have an open gripper and do nothing else in that step,
  to that ring (the authors' reading, DESIGN.md: a hand-over costs 7 actions).
* ``grasp(A,ring,C)`` needs ``at(A,ring,C)`` and, by constraint 1, an open gripper.
* ``extract(A,ring,C)`` needs ``in_hand(A,ring,C)`` with the ring on a peg; the ring is off it.
* ``release(A)`` needs ``closed_gripper(A)``. The ring in the hand, if any, stays on the peg it
  sits on, or in the other arm's hand; otherwise the arm must be at a peg and the ring lands on
  it (a ring is never dropped on the base). By constraint 3 that peg holds no other ring.
* An arm that carries its ring away (any move with the ring in its hand) leaves the other
  arm, if it was waiting at that ring, at no place: it is where the ring was. *choice*
* Constraint 2: an arm holding a ring that sits on a peg does not move. A ring held by both arms
  is not carried, nor while the other arm is grasping it in the same step. The two arms are
  never at the same ring or the same peg.
* Goal: every ring reachable by an arm or held (the paper: "all reachable rings") is on the peg
  of its colour **and released**. *choice*, a deliberate deviation from the paper's goal text:
  an arm still holding its ring cannot leave, and the simulator's judge requires that nobody
  holds it. So a ring held on its own peg needs one action, ``release``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

from autosurg.world import ARMS, PEG_NAMES, SensedFacts

Location = tuple  # ("ring", C) | ("peg", P) | ("center",); None: where the arm started
Action = tuple  # (kind, arm, obj or None)
KINDS = ("move_ring", "move_peg", "move_center", "grasp", "extract", "release")
MOVES = ("move_ring", "move_peg", "move_center")
CENTER: Location = ("center",)
#: the paper's executability constraints (1)-(3), by the names of the encoding's enforce/1
CONSTRAINTS = ("grasp_closed", "move_on_peg", "occupied_peg")


class State(NamedTuple):
    """A state of the task. Per-arm tuples are indexed like :data:`~autosurg.world.ARMS`.

    Attributes
    ----------
    loc : per arm, its :data:`Location` or None (where it started: no ring, no peg)
    hand : per arm, the ring it holds or None
    closed : per arm, whether its gripper is closed
    on : frozenset of (ring, peg)
    moved : frozenset of rings grasped at least once, or held at the start
    """

    loc: tuple
    hand: tuple
    closed: tuple
    on: frozenset
    moved: frozenset

    def peg_of(self, ring: str) -> str | None:
        """The peg ``ring`` sits on, or None."""
        for r, p in self.on:
            if r == ring:
                return p
        return None

    def holders(self, ring: str) -> tuple[int, ...]:
        """Indices of the arms holding ``ring``."""
        return tuple(i for i in (0, 1) if self.hand[i] == ring)

    def is_home(self, ring: str) -> bool:
        """On the peg of its colour and held by no arm (the goal, per ring)."""
        return (ring, ring) in self.on and ring not in self.hand


@dataclass(frozen=True)
class Problem:
    """The task as the sensed facts give it.

    Attributes
    ----------
    rings : rings present (in the facts), vocabulary order
    goal : rings the goal is about (reachable or held)
    reach_ring : (arm, ring) sensed reachable
    reach_peg : (arm, peg) reachable
    pegs : pegs some arm reaches (an arm can go to no other)
    initial : the sensed state (arms where they started)
    enforce : the executability constraints that hold (all three; explaining a failure drops
        some: without ``grasp_closed`` an arm may grasp with a gripper closed on nothing, a
        hand holds one ring still)
    """

    rings: tuple[str, ...]
    goal: frozenset
    reach_ring: frozenset
    reach_peg: frozenset
    pegs: tuple[str, ...]
    initial: State
    enforce: frozenset = frozenset(CONSTRAINTS)

    @classmethod
    def from_facts(cls, facts: SensedFacts) -> Problem:
        """The problem of validated ``facts`` (distances are not part of it)."""
        hand = tuple(next((r for b, r in facts.in_hand if b == a), None) for a in ARMS)
        closed = tuple(a in facts.closed_grippers for a in ARMS)
        initial = State((None, None), hand, closed, frozenset(facts.on), frozenset(r for r in hand if r))
        pegs = tuple(p for p in PEG_NAMES if any((a, p) in facts.reachable_pegs for a in ARMS))
        return cls(
            tuple(facts.present_rings()),
            frozenset(facts.goal_rings()),
            frozenset(facts.reachable_rings),
            frozenset(facts.reachable_pegs),
            pegs,
            initial,
        )

    # ------------------------------------------------------------------ the rules
    def reaches_ring(self, s: State, arm: int, ring: str) -> bool:
        """``reachable(A,ring,C)`` now: as sensed until the ring is moved, then where its peg is."""
        if ring not in s.moved:
            return (ARMS[arm], ring) in self.reach_ring
        peg = s.peg_of(ring)
        return peg is not None and (ARMS[arm], peg) in self.reach_peg

    def action_errors(self, s: State, action: Action) -> Iterator[str]:
        """Why ``action`` alone cannot be taken in ``s``: its preconditions and the
        constraints on one arm (nothing when it can)."""
        kind, arm_name, obj = action
        arm = ARMS.index(arm_name)
        other = 1 - arm
        held = s.hand[arm]
        if kind in MOVES and held is not None:
            if s.peg_of(held) is not None and "move_on_peg" in self.enforce:
                yield f"{arm_name} cannot move: ring {held} in its hand is still on a peg (extract first)"
            if s.hand[other] == held:
                yield f"{arm_name} cannot move: ring {held} is held by both arms"
        if kind == "move_ring":
            if not self.reaches_ring(s, arm, obj):
                yield f"{arm_name} does not reach ring {obj}"
        elif kind == "move_peg":
            if (arm_name, obj) not in self.reach_peg:
                yield f"{arm_name} does not reach peg {obj}"
        elif kind == "move_center":
            if held is None:
                yield f"{arm_name} moves to the centre with no ring in its hand"
            if s.closed[other]:
                yield f"{ARMS[other]} cannot receive a hand-over: its gripper is closed"
        elif kind == "grasp":
            if s.loc[arm] != ("ring", obj):
                yield f"{arm_name} grasps ring {obj} without being at it"
            if held is not None:
                yield f"{arm_name} grasps ring {obj} while holding ring {held}"
            elif s.closed[arm] and "grasp_closed" in self.enforce:
                yield f"{arm_name} grasps ring {obj} with a closed gripper"
        elif kind == "extract":
            if held != obj or s.peg_of(obj) is None:
                yield f"{arm_name} extracts ring {obj}, which it does not hold on a peg"
        elif kind == "release":
            if not s.closed[arm]:
                yield f"{arm_name} releases an open gripper"
            elif held is not None and s.peg_of(held) is None and s.hand[other] != held:
                where = s.loc[arm]
                if where is None or where[0] != "peg":
                    yield f"{arm_name} would drop ring {held} away from any peg"
                else:
                    sitting = [r for r, p in s.on if p == where[1]]
                    if sitting and "occupied_peg" in self.enforce:
                        yield f"{arm_name} places ring {held} on peg {where[1]}, occupied by ring {sitting[0]}"
        else:
            yield f"unknown action {action!r}"

    def step_errors(self, s: State, step: tuple, parallel: bool) -> list[str]:
        """Why the step (a tuple of actions) cannot be taken in ``s`` (empty when it can)."""
        errors: list[str] = []
        arms = [a[1] for a in step]
        if not step:
            return errors
        if not parallel and len(step) > 1:
            errors.append("more than one action in a sequential step")
        if len(set(arms)) != len(arms) or not set(arms) <= set(ARMS):
            errors.append(f"each action of a step needs an arm of its own, got {arms}")
            return errors
        for action in step:
            errors.extend(self.action_errors(s, action))
        errors.extend(joint_errors(s, step))
        if not errors:
            errors.extend(state_errors(apply(s, step)))
        return errors

    def is_goal(self, s: State) -> bool:
        """Every goal ring on the peg of its colour, released."""
        return all(s.is_home(r) for r in self.goal)

    def candidates(self, arm: int) -> list[Action]:
        """Every action of ``arm`` the problem's objects allow (applicable or not)."""
        name = ARMS[arm]
        acts: list[Action] = [("move_ring", name, r) for r in self.rings]
        acts += [("move_peg", name, p) for p in self.pegs]
        acts += [("move_center", name, None), ("release", name, None)]
        acts += [("grasp", name, r) for r in self.rings] + [("extract", name, r) for r in self.rings]
        return acts

    def checked_successors(self, s: State, parallel: bool) -> Iterator[tuple[tuple, State]]:
        """Every (step, next state) that can be taken in ``s``, by the rules above as written
        (:func:`autosurg.reasoning.search.successors` is the fast path, tested against this)."""
        singles = [[a for a in self.candidates(i) if next(self.action_errors(s, a), None) is None] for i in (0, 1)]
        steps: list[tuple[Action, ...]]
        if parallel:
            steps = [(a,) for a in singles[0]] + [(b,) for b in singles[1]]
            steps += [(a, b) for a in singles[0] for b in singles[1]]
        else:
            steps = [(a,) for a in singles[0] + singles[1]]
        for step in steps:
            if len(step) > 1 and next(joint_errors(s, step), None) is not None:
                continue
            n = apply(s, step)
            if next(state_errors(n), None) is None:
                yield step, n


def joint_errors(s: State, step: tuple) -> Iterator[str]:
    """Constraints between the two arms' actions in one step (the receiver of a hand-over
    does nothing else; an arm does not carry a ring the other is grasping)."""
    kinds = {a[1]: a for a in step}
    for arm_name, action in kinds.items():
        arm = ARMS.index(arm_name)
        other = ARMS[1 - arm]
        if action[0] == "move_center" and other in kinds:
            yield f"{other} acts while {arm_name} hands a ring over"
        held = s.hand[arm]
        theirs = kinds.get(other)
        if (
            action[0] in MOVES
            and held is not None
            and theirs is not None
            and theirs[0] == "grasp"
            and theirs[2] == held
        ):
            yield f"{arm_name} moves ring {held} while {other} grasps it"


def state_errors(s: State) -> Iterator[str]:
    """Constraints on a state: the arms are never at the same ring or the same peg."""
    if s.loc[0] is not None and s.loc[0] == s.loc[1] and s.loc[0] != CENTER:
        yield f"both arms at {s.loc[0][0]} {s.loc[0][1]}"


#: Index of each arm in the per-arm tuples of :class:`State`.
_ARM_INDEX = {name: i for i, name in enumerate(ARMS)}


def apply(s: State, step: tuple) -> State:
    """The state after ``step`` (effects computed from ``s``; no checks). The search calls
    this for every edge it explores: the ring sets are shared with ``s`` unless an action of
    the step changes them."""
    loc, hand, closed = list(s.loc), list(s.hand), list(s.closed)
    on, moved = s.on, s.moved
    for kind, arm_name, obj in step:
        arm = _ARM_INDEX[arm_name]
        held = s.hand[arm]
        if kind == "move_ring":
            loc[arm] = ("ring", obj)
        elif kind == "move_peg":
            loc[arm] = ("peg", obj)
        elif kind == "move_center":
            loc[arm] = CENTER
            loc[1 - arm] = ("ring", held)
        elif kind == "grasp":
            hand[arm], closed[arm] = obj, True
            if obj not in moved:
                moved = moved | {obj}
        elif kind == "extract":
            on = frozenset((r, p) for r, p in on if r != obj)
        elif kind == "release":
            hand[arm], closed[arm] = None, False
            if held is not None and s.peg_of(held) is None and s.hand[1 - arm] != held:
                where = s.loc[arm]
                if where is not None and where[0] == "peg":
                    on = on | {(held, where[1])}
    # an arm carrying its ring away leaves the other arm, waiting at that ring, at no place
    movers = {a[1] for a in step if a[0] in MOVES}
    for kind, arm_name, _ in step:
        arm = _ARM_INDEX[arm_name]
        held, other = s.hand[arm], 1 - arm
        if (
            kind in ("move_ring", "move_peg")
            and held is not None
            and s.loc[other] == ("ring", held)
            and ARMS[other] not in movers
        ):
            loc[other] = None
    return State(tuple(loc), tuple(hand), tuple(closed), on, moved)


# ---------------------------------------------------------------------- spelling
def atom(action: Action) -> str:
    """The paper's spelling of an action, e.g. ``move(psm1,ring,red)``."""
    kind, arm, obj = action
    if kind == "move_ring":
        return f"move({arm},ring,{obj})"
    if kind == "move_peg":
        return f"move({arm},peg,{obj})"
    if kind == "move_center":
        return f"move({arm},center)"
    if kind == "release":
        return f"release({arm})"
    return f"{kind}({arm},ring,{obj})"


def parse_atom(text: str) -> Action:
    """The action of a paper-spelled atom (the inverse of :func:`atom`).

    Raises
    ------
    ValueError
        for text that spells no action.
    """
    name, _, rest = text.replace(" ", "").partition("(")
    args = rest[:-1].split(",") if rest.endswith(")") else []
    if name == "move" and len(args) == 3 and args[1] in ("ring", "peg"):
        return (f"move_{args[1]}", args[0], args[2])
    if name == "move" and args[1:] == ["center"]:
        return ("move_center", args[0], None)
    if name == "release" and len(args) == 1:
        return ("release", args[0], None)
    if name in ("grasp", "extract") and len(args) == 3 and args[1] == "ring":
        return (name, args[0], args[2])
    raise ValueError(f"{text!r} is not an action of the domain")


def fluents(s: State) -> set[str]:
    """The state as the paper's fluents (``at(psm1,ring,red)``, ``in_hand(psm1,ring,red)``,
    ``closed_gripper(psm1)``, ``on(ring,red,peg,grey1)``): what explanations cite."""
    out = {f"on(ring,{r},peg,{p})" for r, p in s.on}
    for i, arm in enumerate(ARMS):
        where = s.loc[i]
        if where == CENTER:
            out.add(f"at({arm},center)")
        elif where is not None:
            out.add(f"at({arm},{where[0]},{where[1]})")
        if s.hand[i] is not None:
            out.add(f"in_hand({arm},ring,{s.hand[i]})")
        if s.closed[i]:
            out.add(f"closed_gripper({arm})")
    return out

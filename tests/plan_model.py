"""An independent model of the peg-and-ring domain for checking plans.

Written from the paper's description (actions, preconditions, effects, the three
executability constraints) and the physical rules of the two-arm scene, without looking
at the ASP encoding's pruning rules. Used by the tests as a plan checker and for
breadth-first search of the shortest horizon.
"""

from __future__ import annotations

import re
from collections import deque
from dataclasses import dataclass
from itertools import product

from autosurg.world import ARMS, PEG_NAMES, SensedFacts, other_arm


@dataclass(frozen=True)
class State:
    at: frozenset  # (arm, location) with location ("ring", C) | ("peg", P) | ("center",)
    hand: frozenset  # (arm, ring)
    closed: frozenset  # arms
    on: frozenset  # (ring, peg)
    moved: frozenset  # rings grasped at least once (or held at the start)


def initial_state(facts: SensedFacts) -> State:
    return State(frozenset(), frozenset(facts.in_hand), frozenset(facts.closed_grippers), frozenset(facts.on),
                 frozenset(r for _, r in facts.in_hand))


def parse(atom: str) -> tuple[str, ...]:
    m = re.fullmatch(r"([a-z]+)\((.*)\)", atom)
    return (m.group(1), *m.group(2).split(","))


def _holding(s: State, arm: str) -> str | None:
    return next((r for a, r in s.hand if a == arm), None)


def _at(s: State, arm: str):
    return next((loc for a, loc in s.at if a == arm), None)


def _peg_of(s: State, ring: str) -> str | None:
    return next((p for r, p in s.on if r == ring), None)


def _reaches_ring(facts: SensedFacts, s: State, arm: str, ring: str) -> bool:
    if ring not in s.moved:
        return (arm, ring) in facts.reachable_rings
    peg = _peg_of(s, ring)
    return peg is not None and (arm, peg) in facts.reachable_pegs


def violations(facts: SensedFacts, s: State, step: list[str], parallel: bool) -> list[str]:
    """Why the joint action ``step`` cannot be executed in state ``s`` (empty if it can)."""
    errs = []
    acts = [parse(a) for a in step]
    arms = [a[1] for a in acts]
    if not parallel and len(acts) > 1:
        errs.append("more than one action in a sequential step")
    if len(set(arms)) != len(arms):
        errs.append("two actions of one arm in a step")
    for act in acts:
        kind, arm = act[0], act[1]
        held = _holding(s, arm)
        if kind == "move":
            if held is not None and _peg_of(s, held) is not None:
                errs.append(f"{step}: {arm} moves a ring still on a peg (extract first)")
            if held is not None and (other_arm(arm), held) in s.hand:
                errs.append(f"{step}: {arm} moves a ring both arms hold")
            if held is not None and f"grasp({other_arm(arm)},ring,{held})" in step:
                errs.append(f"{step}: {arm} moves a ring the other arm is grasping")
            if act[2] == "ring" and not _reaches_ring(facts, s, arm, act[3]):
                errs.append(f"{step}: {arm} does not reach ring {act[3]}")
            if act[2] == "peg" and (arm, act[3]) not in facts.reachable_pegs:
                errs.append(f"{step}: {arm} does not reach peg {act[3]}")
            if act[2] == "center":
                if held is None:
                    errs.append(f"{step}: move to the centre with an empty hand")
                if other_arm(arm) in s.closed:
                    errs.append(f"{step}: hand-over to an arm with a closed gripper")
                if other_arm(arm) in arms:
                    errs.append(f"{step}: the receiving arm acts during the hand-over approach")
        elif kind == "grasp":
            if _at(s, arm) != ("ring", act[3]):
                errs.append(f"{step}: {arm} grasps ring {act[3]} without being at it")
            if arm in s.closed:
                errs.append(f"{step}: {arm} grasps with a closed gripper")
        elif kind == "extract":
            if held != act[3] or _peg_of(s, act[3]) is None:
                errs.append(f"{step}: {arm} extracts ring {act[3]} it does not hold on a peg")
        elif kind == "release":
            if arm not in s.closed:
                errs.append(f"{step}: {arm} releases an open gripper")
            loc = _at(s, arm)
            if held is not None and (other_arm(arm), held) not in s.hand:
                if loc is None or loc[0] != "peg":
                    errs.append(f"{step}: {arm} drops ring {held} away from any peg")
                elif any(p == loc[1] and r != held for r, p in s.on):
                    errs.append(f"{step}: {arm} places ring {held} on occupied peg {loc[1]}")
        else:
            errs.append(f"unknown action {act}")
    return errs


def apply(s: State, step: list[str]) -> State:
    """Effects of a joint action (computed from the state before it, as in the paper)."""
    at, hand, closed, on, moved = dict(s.at), set(s.hand), set(s.closed), set(s.on), set(s.moved)
    for act in map(parse, step):
        kind, arm = act[0], act[1]
        held = _holding(s, arm)
        if kind == "move":
            if act[2] == "center":
                at[arm] = ("center",)
                at[other_arm(arm)] = ("ring", held)
            else:
                at[arm] = (act[2], act[3])
        elif kind == "grasp":
            hand.add((arm, act[3]))
            closed.add(arm)
            moved.add(act[3])
        elif kind == "extract":
            on = {(r, p) for r, p in on if r != act[3]}
        elif kind == "release":
            closed.discard(arm)
            if held is not None:
                hand.discard((arm, held))
                loc = _at(s, arm)
                if loc is not None and loc[0] == "peg" and (other_arm(arm), held) not in s.hand:
                    on.add((held, loc[1]))
    return State(frozenset(at.items()), frozenset(hand), frozenset(closed), frozenset(on), frozenset(moved))


def state_errors(s: State) -> list[str]:
    locs = [loc for _, loc in s.at if loc != ("center",)]
    return ["both arms at the same place"] if len(locs) != len(set(locs)) else []


def goal_reached(facts: SensedFacts, s: State) -> bool:
    goal = {r for _, r in facts.reachable_rings} | {r for _, r in facts.in_hand}  # the paper: all reachable rings
    return all((r, r) in s.on for r in goal)


def check_plan(facts: SensedFacts, actions: list[dict], horizon: int, parallel: bool) -> list[str]:
    """Replay a plan; return every violated precondition, constraint or goal."""
    s = initial_state(facts)
    errs = []
    for t in range(1, horizon + 1):
        step = [a["atom"] for a in actions if a["step"] == t]
        errs += violations(facts, s, step, parallel)
        s = apply(s, step)
        errs += state_errors(s)
    if any(a["step"] > horizon or a["step"] < 1 for a in actions):
        errs.append("action outside the horizon")
    if not goal_reached(facts, s):
        errs.append(f"goal not reached: on = {sorted(s.on)}")
    return errs


def candidate_actions(facts: SensedFacts, s: State, arm: str) -> list[str]:
    rings = facts.present_rings()
    acts = [f"move({arm},ring,{r})" for r in rings] + [f"move({arm},peg,{p})" for p in PEG_NAMES]
    acts += [f"move({arm},center)", f"release({arm})"]
    acts += [f"grasp({arm},ring,{r})" for r in rings] + [f"extract({arm},ring,{r})" for r in rings]
    return acts


def bfs_horizon(facts: SensedFacts, parallel: bool, max_states: int = 200_000) -> int | None:
    """Shortest horizon by breadth-first search, None when no plan exists."""
    start = initial_state(facts)
    if goal_reached(facts, start):
        return 0
    frontier, seen = deque([(start, 0)]), {start}
    while frontier:
        s, d = frontier.popleft()
        per_arm = [[None] + candidate_actions(facts, s, arm) for arm in ARMS]
        joint = product(*per_arm) if parallel else [(a, None) for a in per_arm[0][1:]] + [(None, b) for b in per_arm[1][1:]]
        for combo in joint:
            step = [a for a in combo if a is not None]
            if not step or violations(facts, s, step, parallel):
                continue
            n = apply(s, step)
            if state_errors(n) or n in seen:
                continue
            if goal_reached(facts, n):
                return d + 1
            seen.add(n)
            if len(seen) > max_states:
                raise RuntimeError("state space larger than the test allows")
            frontier.append((n, d + 1))
    return None


def canonical_form_errors(facts: SensedFacts, actions: list[dict]) -> list[str]:
    """Where a plan leaves the canonical form its planner promises (pruning.lp's comment):
    after a move the arm's next action is the one it prepares (a grasp after reaching a ring,
    a release after reaching a peg or the centre, and the receiving arm's grasp after a
    hand-over approach); after a grasp or an extraction the arm's next action carries the
    ring away (an extraction, a move to a peg or to the centre)."""
    holder = {arm: ring for arm, ring in facts.in_hand}
    expected: dict[str, tuple[str, ...]] = {}  # arm -> atoms its next action may be
    errs = []
    for a in sorted(actions, key=lambda a: (a["step"], a["arm"])):
        arm, atom = a["arm"], a["atom"]
        name, *args = parse(atom)
        if arm in expected and atom not in expected[arm] and not (expected[arm] == ("carry",) and _carries(atom)):
            due = "an action carrying the ring" if expected[arm] == ("carry",) else " or ".join(expected[arm])
            errs.append(f"step {a['step']}: {atom} where {due} was due")
        expected.pop(arm, None)
        if name == "move" and args[1] == "ring":
            expected[arm] = (f"grasp({arm},ring,{args[2]})",)
        elif name == "move":
            expected[arm] = (f"release({arm})",)
            if args[1] == "center" and holder.get(arm):
                other = other_arm(arm)
                expected[other] = (f"grasp({other},ring,{holder[arm]})",)
        elif name in ("grasp", "extract"):
            expected[arm] = ("carry",)
        if name == "grasp":
            holder[arm] = args[2]
        elif name == "release":
            holder.pop(arm, None)
    errs += [f"the plan ends with {arm}'s {' or '.join(due)} still due" for arm, due in expected.items() if due != ("carry",)]
    return errs


def _carries(atom: str) -> bool:
    name, *args = parse(atom)
    return name == "extract" or (name == "move" and args[1] in ("peg", "center"))

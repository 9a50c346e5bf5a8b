"""Independent search over the reference model (:mod:`~autosurg.reasoning.model`).

Breadth-first search for the shortest horizon, the fewest inversions of the closest-first order
among plans of a given horizon (the preference of ``optimize.lp``, recomputed by search), the
distance to the goal of every reachable state, and the plan checker that replays a plan step by
step. Plain and slow on purpose: nothing here is shared with the ASP encoding, so the planner
can be checked against it (``autosurg check planner``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator, Mapping

from autosurg.world import ARMS, SensedFacts

from .model import CENTER, MOVES, Action, Problem, State, apply, parse_atom


class SearchLimit(RuntimeError):
    """The state space is larger than the search was allowed to explore."""


def successors(problem: Problem, s: State, parallel: bool) -> Iterator[tuple[tuple, State]]:
    """Every (step, next state) that can be taken in ``s``: the same as
    :meth:`Problem.checked_successors <autosurg.reasoning.model.Problem.checked_successors>`
    (the tests compare them on random states), with each arm's applicable actions listed
    directly instead of checking every candidate."""
    ring_peg = dict(s.on)
    occupied = set(ring_peg.values())
    per_arm: list[list[Action]] = []
    for i, name in enumerate(ARMS):
        other = 1 - i
        held, loc, closed = s.hand[i], s.loc[i], s.closed[i]
        acts: list[Action] = []
        stuck = held is not None and ((held in ring_peg and "move_on_peg" in problem.enforce) or s.hand[other] == held)
        if not stuck:
            for ring in problem.rings:
                if ring in s.moved:
                    if ring in ring_peg and (name, ring_peg[ring]) in problem.reach_peg:
                        acts.append(("move_ring", name, ring))
                elif (name, ring) in problem.reach_ring:
                    acts.append(("move_ring", name, ring))
            acts += [("move_peg", name, p) for p in problem.pegs if (name, p) in problem.reach_peg]
            if held is not None and not s.closed[other]:
                acts.append(("move_center", name, None))
        if (
            loc is not None
            and loc[0] == "ring"
            and held is None
            and (not closed or "grasp_closed" not in problem.enforce)
        ):
            acts.append(("grasp", name, loc[1]))
        if held is not None and held in ring_peg:
            acts.append(("extract", name, held))
        if closed and (
            held is None
            or held in ring_peg
            or s.hand[other] == held
            or (
                loc is not None
                and loc[0] == "peg"
                and (loc[1] not in occupied or "occupied_peg" not in problem.enforce)
            )
        ):
            acts.append(("release", name, None))
        per_arm.append(acts)
    steps: list[tuple[Action, ...]] = [(a,) for a in per_arm[0]] + [(b,) for b in per_arm[1]]
    if parallel:
        steps += [
            (a, b)
            for a in per_arm[0]
            if a[0] != "move_center"
            for b in per_arm[1]
            if b[0] != "move_center" and _carry_ok(s, 0, a, b) and _carry_ok(s, 1, b, a)
        ]
    for step in steps:
        n = apply(s, step)
        if n.loc[0] is None or n.loc[0] != n.loc[1] or n.loc[0] == CENTER:
            yield step, n


def _carry_ok(s: State, arm: int, mine: tuple, theirs: tuple) -> bool:
    """Whether ``arm`` may take ``mine`` while the other arm grasps: not a move carrying the
    ring it grasps."""
    return not (mine[0] in MOVES and theirs[0] == "grasp" and theirs[2] == s.hand[arm])


def shortest_horizon(problem: Problem, parallel: bool, max_states: int = 300_000) -> int | None:
    """The fewest steps that reach the goal, None when no plan exists.

    Raises
    ------
    SearchLimit
        when more than ``max_states`` states would be explored.
    """
    start = problem.initial
    if problem.is_goal(start):
        return 0
    if any(not _can_get_home(problem, r) for r in problem.goal):
        return None
    frontier, seen = deque([(start, 0)]), {start}
    while frontier:
        s, depth = frontier.popleft()
        for _, n in successors(problem, s, parallel):
            if n in seen:
                continue
            if problem.is_goal(n):
                return depth + 1
            seen.add(n)
            if len(seen) > max_states:
                raise SearchLimit(f"more than {max_states} states")
            frontier.append((n, depth + 1))
    return None


def _can_get_home(problem: Problem, ring: str) -> bool:
    """False when ``ring`` is off its peg and no arm reaches that peg: a ring comes onto a peg
    only when an arm at the peg releases it (a shortcut for the commonest dead end)."""
    return (ring, ring) in problem.initial.on or any((a, ring) in problem.reach_peg for a in ARMS)


def distances_to_goal(problem: Problem, parallel: bool, max_states: int = 300_000) -> dict[State, int]:
    """Every state reachable from the initial one that can reach the goal, with its distance
    (fewest steps) to it.

    Raises
    ------
    SearchLimit
        when more than ``max_states`` states are reachable.
    """
    edges: dict[State, list[State]] = {}
    frontier = deque([problem.initial])
    edges[problem.initial] = []
    while frontier:
        s = frontier.popleft()
        for _, n in successors(problem, s, parallel):
            if n not in edges:
                if len(edges) >= max_states:
                    raise SearchLimit(f"more than {max_states} states")
                edges[n] = []
                frontier.append(n)
            edges[n].append(s)  # reversed
    dist = {s: 0 for s in edges if problem.is_goal(s)}
    frontier = deque(dist)
    while frontier:
        s = frontier.popleft()
        for p in edges[s]:
            if p not in dist:
                dist[p] = dist[s] + 1
                frontier.append(p)
    return dist


def farther_pairs(facts: SensedFacts) -> frozenset:
    """``(arm1, ring1, arm2, ring2)`` with ``distance(arm1,ring1) > distance(arm2,ring2)``: the
    pairs whose order counts as an inversion (optimize.lp's ``farther/4``)."""
    return frozenset((a1, c1, a2, c2) for a1, c1, d1 in facts.distances for a2, c2, d2 in facts.distances if d1 > d2)


def _pick_ups(step: tuple, came_to: tuple) -> tuple[list[tuple[str, str]], tuple]:
    """The pick-ups of ``step`` ((ring, arm): a grasp by an arm that came to that ring by its
    own move and has not been moved since) and, per arm, the ring it came to so afterwards
    (or None)."""
    picks = []
    after = list(came_to)
    for kind, arm, obj in step:
        i = ARMS.index(arm)
        if kind == "grasp" and came_to[i] == obj:
            picks.append((obj, arm))
        if kind == "move_ring":
            after[i] = obj
        elif kind in MOVES:
            after[i] = None
            if kind == "move_center":
                after[1 - i] = None  # the hand-over approach moves the other arm too
    return picks, tuple(after)


def fewest_inversions(
    problem: Problem, farther: frozenset, parallel: bool, horizon: int, max_states: int = 300_000
) -> int | None:
    """The fewest inversions of the closest-first order over plans of exactly ``horizon`` steps
    (None when there is none): a ring C1 first picked up (``grasp(A1,ring,C1)`` by an arm that
    came to it by its own ``move(A1,ring,C1)`` and was not moved since) at an earlier step than a
    ring C2 (by ``A2``) with ``(A1, C1, A2, C2)`` in ``farther``. Rings first picked up in the
    same step are not ordered. Layered search over (state, first pick-ups, the ring each arm
    came to), keeping only the states from which the goal can still be reached in the steps
    left (:func:`distances_to_goal`).

    Raises
    ------
    SearchLimit
        when more than ``max_states`` states are reachable, or held by a layer.
    """
    dist = distances_to_goal(problem, parallel, max_states)
    layer: dict[tuple, int] = {(problem.initial, frozenset(), (None, None)): 0}
    for depth in range(horizon):
        nxt: dict[tuple, int] = {}
        left = horizon - depth - 1
        for (s, firsts, last_moves), cost in layer.items():
            for step, n in successors(problem, s, parallel):
                if dist.get(n, left + 1) > left:
                    continue
                picks, last = _pick_ups(step, last_moves)
                new = [(c, a) for c, a in picks if all(c != d for d, _ in firsts)]
                added = cost + sum((a1, c1, a2, c2) in farther for c2, a2 in new for c1, a1 in firsts)
                key = (n, firsts | frozenset(new), last)
                if key not in nxt or nxt[key] > added:
                    nxt[key] = added
        if len(nxt) > max_states:
            raise SearchLimit(f"more than {max_states} states in one layer")
        layer = nxt
    costs = [c for (s, _, _), c in layer.items() if problem.is_goal(s)]
    return min(costs) if costs else None


def inversions(plan: Iterable[tuple[int, str]], farther: frozenset) -> int:
    """The inversions of the closest-first order in ``plan`` ((step, atom) pairs)."""
    by_step: dict[int, list] = {}
    for step, text in plan:
        by_step.setdefault(step, []).append(parse_atom(text))
    first: dict[str, tuple[int, str]] = {}
    last: tuple = (None, None)
    for step in sorted(by_step):
        picks, last = _pick_ups(tuple(by_step[step]), last)
        for ring, arm in picks:
            first.setdefault(ring, (step, arm))
    return sum(
        (a1, c1, a2, c2) in farther for c1, (t1, a1) in first.items() for c2, (t2, a2) in first.items() if t1 < t2
    )


def replay(
    problem: Problem, plan: Iterable[tuple[int, str, str]], horizon: int, parallel: bool
) -> tuple[list[str], list[State]]:
    """Replay ``plan`` ((step, arm, atom) triples) for ``horizon`` steps.

    Returns
    -------
    errors : every violated precondition or constraint, a missed goal, malformed actions
    states : the state before step 1 and after each step (``horizon + 1`` states, fewer when
        an action cannot be read)
    """
    errors: list[str] = []
    by_step: dict[int, list] = {}
    for step, arm, text in plan:
        try:
            action = parse_atom(text)
        except ValueError as exc:
            errors.append(str(exc))
            continue
        if action[1] != arm:
            errors.append(f"step {step}: {text} is listed under arm {arm}")
        if arm not in ARMS:
            errors.append(f"step {step}: unknown arm {arm!r}")
            continue
        if not 1 <= step <= horizon:
            errors.append(f"step {step}: {text} lies outside the horizon 1..{horizon}")
            continue
        by_step.setdefault(step, []).append(action)
    s = problem.initial
    states = [s]
    for t in range(1, horizon + 1):
        actions = tuple(sorted(by_step.get(t, []), key=lambda a: a[1]))
        errors += [f"step {t}: {e}" for e in problem.step_errors(s, actions, parallel)]
        s = apply(s, actions)
        states.append(s)
    if not problem.is_goal(s):
        missing = sorted(r for r in problem.goal if not s.is_home(r))
        errors.append(f"goal not reached at step {horizon}: ring(s) {', '.join(missing)} not home and released")
    return errors, states


def check_plan(facts: SensedFacts, plan: Iterable, horizon: int, parallel: bool) -> list[str]:
    """Every error of a plan replayed from ``facts``; ``plan`` holds (step, arm, atom) triples,
    mappings with those keys (``Action.to_json()``) or objects with those attributes."""
    return replay(Problem.from_facts(facts), _triples(plan), horizon, parallel)[0]


def _triples(plan: Iterable) -> list[tuple[int, str, str]]:
    out = []
    for item in plan:
        if isinstance(item, Mapping):
            out.append((item["step"], item["arm"], item["atom"]))
        elif isinstance(item, tuple):
            out.append(item)
        else:
            out.append((item.step, item.arm, item.atom))
    return out


__all__ = [
    "SearchLimit",
    "check_plan",
    "successors",
    "distances_to_goal",
    "farther_pairs",
    "fewest_inversions",
    "inversions",
    "replay",
    "shortest_horizon",
]

"""Whether any plan exists, by exhaustive search over the reference model; why not, when none.

Refuting horizons one by one with the ASP program cannot prove that no plan exists at all
(no horizon is known to be long enough), and refuting long horizons is slow exactly when the
rings block each other (two arms, a few pegs). The model's state space is small, so the
planner asks it: a greedy best-first search (fewest remaining actions first, by
:func:`~autosurg.reasoning.costs.need`) finds a plan quickly when there is one (its length
bounds the horizons the ASP program must try) and visits every reachable state when there is
none, which proves it. States where some ring has no route (:mod:`~autosurg.reasoning.costs`:
its peg is out of reach) are dead ends and are not expanded. With some executability
constraint dropped (explaining a failure) that reasoning does not apply, and no state is cut.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import time
from collections.abc import Iterable

from .costs import need
from .model import CONSTRAINTS, Problem, State
from .search import successors


class OutOfTime(RuntimeError):
    """The search did not finish before its deadline."""


def _remaining(problem: Problem, s: State, prune: bool) -> int | None:
    total = 0
    for ring in problem.goal:
        n = need(problem, s, ring)
        if n is None:
            if prune:
                return None
            continue
        total += n.actions
    return total


def witness_length(problem: Problem, parallel: bool, deadline: float) -> int | None:
    """The length of some plan (not necessarily the shortest), None when no plan exists.

    Raises
    ------
    OutOfTime
        when ``deadline`` (``time.perf_counter``) passes first.
    """
    prune = problem.enforce == frozenset(CONSTRAINTS)
    order = itertools.count()
    first = _remaining(problem, problem.initial, prune)
    if first is None:
        return None
    heap = [(first, next(order), problem.initial, 0)]
    seen = {problem.initial}
    while heap:
        _, _, s, depth = heapq.heappop(heap)
        if problem.is_goal(s):
            return depth
        if time.perf_counter() > deadline:
            raise OutOfTime("the search for any plan ran out of time")
        for _, n in successors(problem, s, parallel):
            if n in seen:
                continue
            seen.add(n)
            h = _remaining(problem, n, prune)
            if h is not None:
                heapq.heappush(heap, (h, next(order), n, depth + 1))
    return None


def conflict(problem: Problem, parallel: bool, deadline: float) -> tuple[list[str], list[str]]:
    """Why no plan exists: a smallest set of goal rings no plan can bring home together
    (deletion-minimal), and the executability constraints without which one could (each of
    them necessary; none: impossible whatever the constraints).

    Raises
    ------
    OutOfTime
        when ``deadline`` passes first.
    """

    def feasible(goal: Iterable[str], enforce: Iterable[str]) -> bool:
        variant = dataclasses.replace(problem, goal=frozenset(goal), enforce=frozenset(enforce))
        return witness_length(variant, parallel, deadline) is not None

    rings = sorted(problem.goal)
    for ring in list(rings):
        trial = [r for r in rings if r != ring]
        if trial and not feasible(trial, CONSTRAINTS):
            rings = trial
    enforced = list(CONSTRAINTS)
    for name in CONSTRAINTS:
        trial = [c for c in enforced if c != name]
        if not feasible(rings, trial):
            enforced = trial
    return rings, enforced

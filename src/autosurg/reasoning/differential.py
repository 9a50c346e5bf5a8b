"""The planner against an independent search: what ``autosurg check planner`` runs.

Each case is a random set of sensed facts (:mod:`~autosurg.reasoning.generate`) planned in a
mode, with or without ``--optimize``, by :class:`~autosurg.reasoning.TaskPlanner` (a shared one,
so re-plans on a live program are checked too, or a fresh one) and compared with breadth-first
search over the reference model (:mod:`~autosurg.reasoning.search`):

* the status: a plan exactly when the search finds one, ``unsatisfiable`` otherwise;
* the horizon equals the shortest, and ``optimal`` is true exactly for plans;
* the lower bound is at most the shortest horizon;
* the plan replays without a violated precondition or constraint and reaches the goal;
* every action's ``enabled_by`` held before its step and its ``achieves`` are changes of its step;
* with ``--optimize``: the reported cost is the plan's own number of inversions and, when it is
  not 0, the fewest any plan of that horizon has (a layered search; skipped, and counted, when
  too large);
* every planner call has a time budget: running out is a disagreement of its own kind.

A case whose state space is larger than the search may explore is skipped and counted.
"""

from __future__ import annotations

import random
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autosurg.world import SensedFacts

from .generate import patterns_of, random_facts
from .model import Problem, fluents
from .plan import PlanResult
from .search import SearchLimit, farther_pairs, fewest_inversions, inversions, replay, shortest_horizon

MODES = ("sequential", "parallel")


@dataclass(frozen=True)
class Disagreement:
    """A case where the planner and the search disagree.

    Attributes
    ----------
    kind : ``status``, ``horizon``, ``optimal``, ``lower_bound``, ``plan``, ``explanation``,
        ``cost``, ``timeout`` or ``error``
    detail : one sentence on what differs
    facts, mode, optimize : the case
    """

    kind: str
    detail: str
    facts: SensedFacts
    mode: str
    optimize: bool

    def pasteable(self) -> str:
        """The case as Python that can be pasted into a test."""
        return f"SensedFacts.from_atoms({self.facts.to_atoms()!r}), mode={self.mode!r}, optimize={self.optimize}"

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "detail": self.detail,
            "mode": self.mode,
            "optimize": self.optimize,
            "atoms": self.facts.to_atoms(),
            "python": self.pasteable(),
        }


@dataclass
class Report:
    """Counts and disagreements of a run."""

    seed: int
    cases: int = 0
    checked: int = 0
    skipped: int = 0
    cost_unchecked: int = 0
    disagreements: list[Disagreement] = field(default_factory=list)
    patterns: Counter = field(default_factory=Counter)
    outcomes: Counter = field(default_factory=Counter)
    seconds: float = 0.0
    clock: defaultdict[str, float] = field(default_factory=lambda: defaultdict(float))  # seconds
    slowest: tuple[float, str] = (0.0, "")

    def to_json(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "cases": self.cases,
            "checked": self.checked,
            "skipped": self.skipped,
            "cost_unchecked": self.cost_unchecked,
            "disagreements": [d.to_json() for d in self.disagreements],
            "outcomes": dict(sorted(self.outcomes.items())),
            "patterns": dict(sorted(self.patterns.items())),
            "seconds": round(self.seconds, 3),
            "planner_s": round(self.clock["planner"], 3),
            "search_s": round(self.clock["search"], 3),
            "slowest_case_s": round(self.slowest[0], 3),
        }


def check_case(
    plan: Callable[..., PlanResult],
    facts: SensedFacts,
    mode: str,
    optimize: bool,
    timeout: float,
    max_states: int = 300_000,
    clock: defaultdict[str, float] | None = None,
) -> tuple[str, list[Disagreement]]:
    """Plan ``facts`` with ``plan(facts, mode, optimize, timeout)`` and compare with the search.

    Returns
    -------
    outcome : ``plan``, ``unsatisfiable``, ``skipped`` (search too large), ``plan, cost
        unchecked`` (the fewest inversions too large to search) or the planner's status
    disagreements : empty when all agree

    ``clock``, when given, accumulates the seconds spent in ``planner`` and ``search``.
    """
    clock = defaultdict(float) if clock is None else clock
    parallel = mode == "parallel"
    problem = Problem.from_facts(facts)
    t0 = time.perf_counter()
    try:
        shortest = shortest_horizon(problem, parallel, max_states)
    except SearchLimit:
        return "skipped", []
    finally:
        clock["search"] += time.perf_counter() - t0

    def differ(kind: str, detail: str) -> list[Disagreement]:
        return [Disagreement(kind, detail, facts, mode, optimize)]

    t0 = time.perf_counter()
    try:
        result = plan(facts, mode, optimize, timeout)
    except Exception as exc:  # a crash is a finding, not the end of the run
        return "error", differ("error", f"the planner raised {type(exc).__name__}: {exc}")
    finally:
        clock["planner"] += time.perf_counter() - t0
    if result.status == "timeout":
        return "timeout", differ("timeout", f"no answer within {timeout:g} s (shortest horizon {shortest})")
    if shortest is None:
        if result.status != "unsatisfiable":
            return result.status, differ(
                "status", f"the planner found a {result.horizon}-step plan; the search finds none"
            )
        if result.optimal:
            return result.status, differ("optimal", "an unsatisfiable result claims optimal: true")
        return result.status, []
    if result.status != "plan":
        return result.status, differ(
            "status", f"the planner says {result.status}; the search finds a {shortest}-step plan"
        )
    found: list[Disagreement] = []
    if result.horizon != shortest:
        found += differ(
            "horizon",
            f"the planner's horizon is {result.horizon}, the shortest is {shortest}"
            f" (optimal: {str(result.optimal).lower()})",
        )
    if not result.optimal:
        found += differ("optimal", "a shortest plan is reported with optimal: false")
    if result.lower_bound > shortest:
        found += differ("lower_bound", f"lower bound {result.lower_bound} exceeds the shortest horizon {shortest}")
    triples = [(a.step, a.arm, a.atom) for a in result.actions]
    errors, states = replay(problem, triples, result.horizon, parallel)
    if errors:
        found += differ("plan", "; ".join(errors[:3]))
    else:
        found += [
            Disagreement("explanation", e, facts, mode, optimize) for e in explanation_errors(facts, result, states)[:1]
        ]
    if optimize and not errors:
        t0 = time.perf_counter()
        costs, searched = _cost_disagreements(problem, facts, result, shortest, parallel, max_states, differ)
        clock["search"] += time.perf_counter() - t0
        found += costs
        if searched is not None:
            return "plan, fewest inversions searched" if searched else "plan, cost unchecked", found
    return result.status, found


def explanation_errors(facts: SensedFacts, result: PlanResult, states: list) -> list[str]:
    """Where an action's ``enabled_by`` did not hold before its step, or its ``achieves`` and
    ``ends`` are not the changes its step made (``states``: from :func:`search.replay`)."""
    sensed = {a for a in facts.to_atoms() if a.startswith("reachable(")}  # the facts that do not change
    errors = []
    changed: dict[int, tuple[set, set]] = {}
    for t in range(1, len(states)):
        before, after = fluents(states[t - 1]), fluents(states[t])
        changed[t] = (after - before, before - after)
    claimed: dict[int, tuple[set, set]] = {t: (set(), set()) for t in changed}
    for a in result.actions:
        before = fluents(states[a.step - 1]) | sensed
        for fact in a.enabled_by:
            negated = fact.startswith("not ")
            holds = (fact[4:] not in before) if negated else (fact in before)
            if not holds:
                errors.append(f"step {a.step}: {a.atom} is said to be enabled by {fact}, which did not hold")
        claimed[a.step][0].update(a.achieves)
        claimed[a.step][1].update(a.ends)
    for t, (added, removed) in changed.items():
        if claimed[t] != (added, removed):
            errors.append(
                f"step {t}: the actions claim to achieve {sorted(claimed[t][0])} and end {sorted(claimed[t][1])}; "
                f"the step achieves {sorted(added)} and ends {sorted(removed)}"
            )
    return errors


def _cost_disagreements(
    problem: Problem,
    facts: SensedFacts,
    result: PlanResult,
    shortest: int,
    parallel: bool,
    max_states: int,
    differ: Callable[[str, str], list[Disagreement]],
) -> tuple[list[Disagreement], bool | None]:
    """Disagreements on the preference, and whether the fewest inversions were searched (None:
    not needed, the plan has none; False: the search was too large)."""
    farther = farther_pairs(facts)
    own = inversions([(a.step, a.atom) for a in result.actions], farther)
    if result.cost != own:
        return differ("cost", f"the reported cost is {result.cost}, the plan has {own} inversions"), None
    if own == 0:  # nothing has fewer
        return [], None
    try:
        best = fewest_inversions(problem, farther, parallel, shortest, max_states)
    except SearchLimit:
        return [], False
    if best is not None and own != best:
        return differ("cost", f"the plan has {own} inversions; a plan of the same horizon has {best}"), True
    return [], True


def run(
    cases: int,
    seed: int,
    modes: tuple[str, ...] = MODES,
    max_rings: int = 3,
    timeout: float = 20.0,
    optimize: str = "both",
    progress: Callable[[int, Report], None] | None = None,
    new_planner: Callable[[], Any] | None = None,
    max_states: int = 300_000,
) -> Report:
    """Generate ``cases`` cases from ``seed`` and check each in every mode of ``modes``.

    Parameters
    ----------
    optimize : "both" (at random per case), "on" or "off"
    progress : called after each case with its index and the report so far
    new_planner : makes a planner (default :class:`~autosurg.reasoning.TaskPlanner`); one is
        shared by the cases and, at random, a fresh one plans a case
    """
    if new_planner is None:
        from .planner import TaskPlanner

        new_planner = TaskPlanner
    rng = random.Random(seed)
    report = Report(seed=seed)
    start = time.perf_counter()
    shared = new_planner()
    for k in range(cases):
        facts = random_facts(rng, max_rings)
        use_optimize = {"on": True, "off": False}.get(optimize, rng.random() < 0.5)
        fresh = rng.random() < 1 / 3
        report.cases += 1
        report.patterns.update(patterns_of(facts))
        for mode in modes:
            planner = new_planner() if fresh else shared
            report.patterns[mode] += 1
            report.patterns["optimize" if use_optimize else "no optimize"] += 1
            t0 = time.perf_counter()
            outcome, found = check_case(planner.plan, facts, mode, use_optimize, timeout, max_states, report.clock)
            took = time.perf_counter() - t0
            if took > report.slowest[0]:
                report.slowest = (took, f"{facts.to_atoms()} {mode} optimize={use_optimize}")
            report.outcomes[outcome] += 1
            report.cost_unchecked += outcome == "plan, cost unchecked"
            if outcome == "skipped":
                report.skipped += 1
            else:
                report.checked += 1
            report.disagreements += found
        if progress is not None:
            progress(k, report)
    report.seconds = time.perf_counter() - start
    return report

"""Reference: Fast Downward (optimal configuration) on a PDDL model of the same domain.

Runs through unified-planning's ``fast-downward-opt`` engine (PyPI ``up-fast-downward``,
an optional ``bench`` extra), which writes the PDDL files and runs Fast Downward's driver in
a subprocess: a Python translator process, then the search process. Besides the wall time of
the whole call, :class:`FastDownwardRun` reports the phases Fast Downward logs itself, so the
search can be compared apart from process start-up and translation. Sequential semantics and
no preference: the model has no "one action per arm per step" plans and no closest-first
preference, so only sequential rows without optimisation are compared with it.
"""

from __future__ import annotations

import re
import tempfile
import time
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from autosurg.world import ARMS, PEG_NAMES, SensedFacts

if TYPE_CHECKING:
    from unified_planning.model import Problem  # optional extra


def problem_text(facts: SensedFacts, name: str = "scenario") -> str:
    """PDDL problem for ``facts`` (objects r-<colour>, p-<peg>, l-<place>)."""
    rings = facts.present_rings()
    objs = [
        f"{' '.join(ARMS)} - arm",
        f"{' '.join('r-' + r for r in rings)} - ring" if rings else "",
        f"{' '.join('p-' + p for p in PEG_NAMES)} - peg",
        f"{' '.join('lr-' + r for r in rings)} {' '.join('lp-' + p for p in PEG_NAMES)} center nowhere - loc",
    ]
    init = ["(other psm1 psm2)", "(other psm2 psm1)", "(is-center center)", "(is-nowhere nowhere)"]
    init += [f"(ringloc r-{r} lr-{r})" for r in rings] + [f"(pegloc p-{p} lp-{p})" for p in PEG_NAMES]
    init += [f"(at {a} nowhere)" for a in ARMS]
    init += [f"(reach-ring {a} r-{r})" for a, r in sorted(facts.reachable_rings)]
    init += [f"(reach-peg {a} p-{p})" for a, p in sorted(facts.reachable_pegs)]
    on = dict(facts.on)
    for r in rings:
        if r in on:
            init += [f"(on r-{r} p-{on[r]})", f"(occupied p-{on[r]})"]
        else:
            init.append(f"(loose r-{r})")
    for a, r in facts.in_hand:
        init += [f"(in-hand {a} r-{r})", f"(holding {a})", f"(moved r-{r})"]
        if r in on:
            init.append(f"(stuck {a})")
    init += [f"(closed {a})" for a in sorted(facts.closed_grippers)]
    # the model's goal: every goal ring on its own peg, held by no arm
    goal = " ".join(
        f"(on r-{r} p-{r}) (not (in-hand psm1 r-{r})) (not (in-hand psm2 r-{r}))" for r in facts.goal_rings()
    )
    return (
        f"(define (problem {name}) (:domain peg-ring)\n  (:objects {' '.join(o for o in objs if o)})\n"
        f"  (:init {' '.join(init)})\n  (:goal (and {goal})))\n"
    )


class FastDownwardRun(NamedTuple):
    """One solve call, its phases read from Fast Downward's own log (None when absent).

    ``total_s`` is the whole unified-planning call (wall clock): writing PDDL, starting the
    driver, the translator and the search processes and reading the plan back. The phases are
    CPU times, as Fast Downward reports them: ``planner_s`` is the driver's "Planner time" (the
    CPU time of the driver and its children, ``driver/util.get_elapsed_time``: translator and
    search with their process start-ups), ``translate_s`` the translator's CPU time (parsing,
    grounding to SAS+; the CPU figure of its ``Done!`` line, so that it nests in
    ``planner_s`` on a loaded host too), ``search_s`` the search component's "Search time"
    (the A* search with LM-cut alone: no translation, no process start-up, no reading of the
    SAS+ task). On an idle host a single-threaded process's CPU and wall-clock times agree.
    """

    plan_length: int | None
    total_s: float
    planner_s: float | None
    translate_s: float | None
    search_s: float | None


_PHASES = {
    "planner_s": re.compile(r"Planner time: ([0-9.]+)s"),
    "translate_s": re.compile(r"^Done! \[([0-9.]+)s CPU, [0-9.]+s wall-clock\]", re.M),
    "search_s": re.compile(r"\] Search time: ([0-9.]+)s"),
}


def log_phases(log: str) -> dict[str, float | None]:
    """The phase times (s) in Fast Downward's driver output, None for a phase it did not print."""
    found = {key: pattern.search(log) for key, pattern in _PHASES.items()}
    return {key: float(m.group(1)) if m else None for key, m in found.items()}


class FastDownward:
    """Parse once per problem, then time ``solve`` calls of Fast Downward (optimal: A* with LM-cut)."""

    def __init__(self) -> None:
        from unified_planning.io import PDDLReader  # optional extra: imported only when used
        from unified_planning.shortcuts import OneshotPlanner, get_environment

        get_environment().credits_stream = None
        self._reader = PDDLReader
        self._planner = OneshotPlanner
        self._domain = resources.files("autosurg.bench") / "pddl" / "peg_ring.pddl"

    def problem(self, facts: SensedFacts) -> Problem:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "problem.pddl"
            path.write_text(problem_text(facts))
            with resources.as_file(self._domain) as domain:
                return self._reader().parse_problem(str(domain), str(path))

    def solve(self, problem: Problem, timeout: float) -> FastDownwardRun:
        """Optimal plan length (None when none or timed out), the call's wall time and its phases."""
        with self._planner(name="fast-downward-opt") as planner:
            t0 = time.perf_counter()
            res = planner.solve(problem, timeout=timeout)
            elapsed = time.perf_counter() - t0
        plan = res.plan
        log = "\n".join(m.message for m in res.log_messages or ())
        return FastDownwardRun(len(plan.actions) if plan is not None else None, elapsed, **log_phases(log))

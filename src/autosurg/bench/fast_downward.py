"""Reference: Fast Downward (optimal configuration) on a PDDL model of the same domain.

Runs through unified-planning's ``fast-downward-opt`` engine (PyPI ``up-fast-downward``,
an optional ``bench`` extra). Sequential semantics only: PDDL has no "one action per arm
per step" parallel plans, so parallel rows compare against the sequential problem and say so.
"""

from __future__ import annotations

import tempfile
import time
from importlib import resources
from pathlib import Path

from autosurg.world import ARMS, PEG_NAMES, SensedFacts


def problem_text(facts: SensedFacts, name: str = "scenario") -> str:
    """PDDL problem for ``facts`` (objects r-<colour>, p-<peg>, l-<place>)."""
    rings = facts.present_rings()
    objs = [f"{' '.join(ARMS)} - arm", f"{' '.join('r-' + r for r in rings)} - ring" if rings else "",
            f"{' '.join('p-' + p for p in PEG_NAMES)} - peg",
            f"{' '.join('lr-' + r for r in rings)} {' '.join('lp-' + p for p in PEG_NAMES)} center nowhere - loc"]
    init = ["(other psm1 psm2)", "(other psm2 psm1)", "(is-center center)"]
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
    goal = " ".join(f"(on r-{r} p-{r}) (not (in-hand psm1 r-{r})) (not (in-hand psm2 r-{r}))" for r in facts.goal_rings())
    return (f"(define (problem {name}) (:domain peg-ring)\n  (:objects {' '.join(o for o in objs if o)})\n"
            f"  (:init {' '.join(init)})\n  (:goal (and {goal})))\n")


class FastDownward:
    """Parse once per problem, then time ``solve`` calls of Fast Downward (optimal)."""

    def __init__(self) -> None:
        from unified_planning.io import PDDLReader  # optional extra: imported only when used
        from unified_planning.shortcuts import OneshotPlanner, get_environment

        get_environment().credits_stream = None
        self._reader = PDDLReader
        self._planner = OneshotPlanner
        self._domain = resources.files("autosurg.bench") / "pddl" / "peg_ring.pddl"

    def problem(self, facts: SensedFacts):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "problem.pddl"
            path.write_text(problem_text(facts))
            with resources.as_file(self._domain) as domain:
                return self._reader().parse_problem(str(domain), str(path))

    def solve(self, problem, timeout: float) -> tuple[int | None, float]:
        """Optimal plan length (None when none or timed out) and wall time of the solve call."""
        with self._planner(name="fast-downward-opt") as planner:
            t0 = time.perf_counter()
            res = planner.solve(problem, timeout=timeout)
            elapsed = time.perf_counter() - t0
        plan = res.plan
        return (len(plan.actions) if plan is not None else None), elapsed

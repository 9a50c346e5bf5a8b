"""The multi-shot ASP task planner.

One clingo ``Control`` lives as long as the planner. Sensed facts are externals, so a
re-plan assigns externals and solves again; time steps already grounded are reused and
only new steps are grounded. Each call searches horizons upward from an admissible lower
bound (:mod:`autosurg.reasoning.bounds`): horizons below the bound are infeasible by
argument, every horizon from the bound to the returned one minus one is refuted by the
solver, so the plan returned is proven shortest. When a few horizons are refuted, an
exhaustive search of the reference model (:mod:`autosurg.reasoning.feasibility`) decides
whether any plan exists at all. Every solve and search has a time budget.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import clingo

from autosurg.world import PEG_NAMES, RING_COLOURS, InputError, SensedFacts
from autosurg.world.scenario import MODES

from . import bounds
from .explain import CONSTRAINTS, build_actions, core_sentence, describe_action
from .feasibility import OutOfTime, conflict, witness_length
from .model import Problem
from .plan import Action, PlanResult

# the programs' pieces, re-exported for the paper-faithful baseline and the tests
from .program import (  # noqa: F401
    ENCODING,
    SHORTEST_ENCODING,
    declared_sensed_externals,
    encoding_statements,
    encoding_text,
    new_program,
    objects_program,
    pegs_of_home,
    preconditions_for,
    sensed_externals,
    sensed_objects,
)

# bound.lp's remaining-action bound is checked at every third step in sequential mode (on
# complete 13 % fewer instructions per plan than at every step, the search nearly unchanged)
# and at every second step in parallel mode, where the per-ring steps and the hand-over chain
# are checked too (a third fewer ground rules on complete than at every step)
SEQUENTIAL_CHECKPOINT_EVERY = 3
PARALLEL_CHECKPOINT_EVERY = 2
#: A model as the planner keeps it: its shown symbols and its cost vector.
_Model = tuple[Sequence[clingo.Symbol], list[int]]
# horizons the ASP program refutes from the lower bound before the reference model is asked
# whether any plan exists. The model's search is there to prove that no plan exists; when one
# does, the ASP program finds it a few horizons on for less: in scenario b (bound 10, shortest
# 15, two rings on each other's pegs) the greedy search wanders a plateau of 663 states, 380 M
# instructions of the plan's 858 M with 3 here, while refuting 13 and 14 costs a few ms each
# (benchmarks/plan_instructions.py: 858 -> 495 M sequential, 1449 -> 631 M parallel). Cases
# with no plan refute 3 horizons more first (random cases: a few % more CPU on those).
REFUTE_BEFORE_SEARCHING_THE_MODEL = 6
# clasp options for the solves that do not optimise: no equivalence preprocessing, no MOMS
# scores to start the heuristic with, no conflict-clause strengthening, watches on the first
# literals. Domain-independent; they shorten the preparation of each solve, which on these
# small programs costs more than the search (complete sequential: 75 M instructions before the
# search, 31 M in it). Measured on every built-in row (benchmarks/plan_instructions.py): 3-9 %
# fewer instructions without optimisation; with optimisation they help some rows and cost
# others (c sequential 289 -> 345 M), whose search is most of the time, so clasp's defaults
# stay there.
PLAIN_SOLVE_OPTIONS = {
    ("asp", "eq"): "0",
    ("solver", "init_moms"): "0",
    ("solver", "strengthen"): "no",
    ("solver", "init_watches"): "first",
}


class PlannerError(RuntimeError):
    """The ASP program and the reference model disagree (a bug, never bad input)."""


class TaskPlanner:
    """Shortest, explained plans for the peg-and-ring task from sensed facts.

    The clingo program covers the rings and pegs sensed so far (fewer objects, smaller
    ground program). Facts that mention a ring or peg it has not seen yet, e.g. a hidden ring
    that becomes visible, make it start a new program covering all objects seen so far; every
    other re-plan reuses the grounded program.

    Parameters
    ----------
    timeout : default time budget per :meth:`plan` call, seconds
    """

    def __init__(self, timeout: float = 10.0) -> None:
        if not timeout > 0:
            raise InputError(f"Expected a positive planning timeout in seconds, got {timeout!r}.")
        self.timeout = float(timeout)
        self._rings: tuple[str, ...] = ()
        self._pegs: tuple[str, ...] = ()
        self._ctl: clingo.Control | None = None
        self._lower_bound_only = False

    def _start_program(
        self, rings: set[str], pegs: set[str], times: dict[str, float], lower_bound_only: bool = False
    ) -> None:
        """A new Control for these objects, base part and time 0 grounded, switches set; with
        ``lower_bound_only`` the program for plans of lower-bound length (shortest.lp)."""
        t0 = time.perf_counter()
        self._rings = tuple(r for r in RING_COLOURS if r in rings)
        self._pegs = tuple(p for p in PEG_NAMES if p in pegs)
        self._lower_bound_only = lower_bound_only
        names = SHORTEST_ENCODING if lower_bound_only else ENCODING
        self._ctl = new_program(self._rings, self._pegs, names)
        self._default_heuristic = str(_section(self._ctl, "solver").heuristic)
        self._default_options = {key: str(getattr(_section(self._ctl, key[0]), key[1])) for key in PLAIN_SOLVE_OPTIONS}
        self._default_trans_ext = str(_section(self._ctl, "asp").trans_ext)
        self._ctl.ground([("base", []), ("state", [clingo.Number(0)])])
        self._parts: set[tuple[str, int]] = {("state", 0)}  # the parametrised parts grounded so far
        self._values: dict[clingo.Symbol, bool | None] = {}  # None: released (neither true nor false)
        self._query: int | None = None
        for ring in self._rings:
            self._set(clingo.Function("goal", [clingo.Function(ring)]), True)
        for name in CONSTRAINTS:
            self._set(clingo.Function("enforce", [clingo.Function(name)]), True)
        self._sensed = declared_sensed_externals(self._ctl, (names, self._rings, self._pegs))  # assigned by _search
        self._sensed_set = frozenset(self._sensed)
        self._values.update(dict.fromkeys(self._sensed, False))  # an #external starts false
        self._values[clingo.Function("query", [clingo.Number(0)])] = False
        self._preconditions = preconditions_for(self._rings, self._pegs)
        times["ground_s"] += time.perf_counter() - t0

    # ------------------------------------------------------------------ public
    def plan(
        self,
        facts: SensedFacts,
        mode: str = "sequential",
        optimize: bool = False,
        timeout: float | None = None,
    ) -> PlanResult:
        """A shortest plan for ``facts``, or why there is none.

        Parameters
        ----------
        facts : sensed facts (validated here; inconsistent facts raise before solving)
        mode : "sequential" (one action per step) or "parallel" (one per arm per step)
        optimize : among shortest plans, approach the closest ring first (see optimize.lp)
        timeout : time budget in seconds for this call (default: the planner's)

        Raises
        ------
        InputError
            for a bad mode or timeout; InconsistentFactsError for contradictory facts.
        """
        start = time.perf_counter()
        if mode not in MODES:
            raise InputError(f"Expected a planning mode in {MODES}, got {mode!r}.")
        budget = self.timeout if timeout is None else timeout
        if not budget > 0:
            raise InputError(f"Expected a positive planning timeout in seconds, got {timeout!r}.")
        facts.validate()
        times = {"ground_s": 0.0, "solve_s": 0.0}
        parallel = mode == "parallel"
        lb = bounds.lower_bound(facts, parallel)
        goal_rings = facts.goal_rings()
        header = [
            f"Goal: {', '.join(f'on(ring,{r},peg,{r})' for r in goal_rings) + ', each released' if goal_rings else 'nothing to do'}."
        ]

        blocked = bounds.unplaceable_rings(facts)
        if blocked:
            core = [bounds.explain_unplaceable(facts, r) for r in blocked]
            return self._finish(
                PlanResult("unsatisfiable", 0, False, explanation=header + core, lower_bound=lb, core=core),
                times,
                start,
            )

        deadline = start + budget
        rings, pegs = sensed_objects(facts)
        if not self._covers(rings, pegs) and self._home_pegs_suffice(facts, mode, optimize, lb):
            # a plan of lb steps is proven shortest whatever the program, so try it first on a
            # smaller program: without free pegs, with constraints only such plans satisfy
            home = pegs_of_home(facts)
            if not self._covers(rings, home, lower_bound_only=True):
                self._start_program(rings | set(self._rings), home | set(self._pegs), times, lower_bound_only=True)
            result = self._search(facts, mode, optimize, lb, lb, lb, deadline, budget, header, times)
            if result is not None:
                return self._finish(result, times, start)
        if not self._covers(rings, pegs):
            self._start_program(rings | set(self._rings), pegs | set(self._pegs), times)
        first_refuted = lb + REFUTE_BEFORE_SEARCHING_THE_MODEL
        result = self._search(facts, mode, optimize, lb, first_refuted - 1, lb, deadline, budget, header, times)
        if result is not None:
            return self._finish(result, times, start)
        # no plan near the bound: ask the reference model whether any plan exists
        problem = Problem.from_facts(facts)
        try:
            t0 = time.perf_counter()
            length = witness_length(problem, parallel, deadline)
        except OutOfTime:
            return self._finish(self._timeout(header, budget, lb, first_refuted), times, start)
        finally:
            times["solve_s"] += time.perf_counter() - t0
        if length is None:
            return self._finish(
                self._unsatisfiable(facts, problem, parallel, header, lb, first_refuted - 1, deadline), times, start
            )
        result = self._search(
            facts,
            mode,
            optimize,
            first_refuted,
            max(length, first_refuted),
            lb,
            deadline,
            budget,
            header,
            times,
            refuted_before=first_refuted - lb,
        )
        if result is not None:
            return self._finish(result, times, start)
        raise PlannerError(
            f"The ASP program has no plan of at most {length} steps although the reference model has one "
            f"for {facts.to_atoms()} ({mode}): a pruning rule removed every plan; please report this."
        )

    def _timeout(self, header: list[str], budget: float, lb: int, horizon: int) -> PlanResult:
        explanation = header + [
            f"timeout: no plan found within {budget:g} s; horizons {lb}..{horizon - 1} were refuted, "
            f"the search for any plan was still running."
        ]
        return PlanResult("timeout", horizon, False, explanation=explanation, lower_bound=lb)

    def _unsatisfiable(
        self,
        facts: SensedFacts,
        problem: Problem,
        parallel: bool,
        header: list[str],
        lb: int,
        last: int,
        deadline: float,
    ) -> PlanResult:
        """The result when no plan exists (the model's search visited every reachable state),
        with the conflicting goals and constraints (:func:`~autosurg.reasoning.feasibility.conflict`)."""
        explanation = header + [
            f"No plan exists: the horizons {lb}..{last} were refuted and a search of every state "
            "reachable from the sensed facts finds none."
        ]
        try:
            rings, constraints = conflict(problem, parallel, deadline)
        except OutOfTime:
            core = ["The conflict could not be narrowed down within the time budget."]
        else:
            core = [core_sentence(facts, rings, constraints)]
            if "occupied_peg" in constraints:
                occupied = ", ".join(f"peg {p} holds ring {r}" for r, p in sorted(facts.on))
                free = [
                    p
                    for p in PEG_NAMES
                    if p not in {p for _, p in facts.on} and any(q == p for _, q in facts.reachable_pegs)
                ]
                core.append(
                    f"Occupied pegs as sensed: {occupied or 'none'}; reachable pegs free: {', '.join(free) or 'none'}."
                )
        return PlanResult("unsatisfiable", last, False, explanation=explanation + core, lower_bound=lb, core=core)

    # ------------------------------------------------------------------ internals
    @property
    def _control(self) -> clingo.Control:
        """The current program (every caller runs after :meth:`_start_program` made one)."""
        if self._ctl is None:
            raise RuntimeError("TaskPlanner: no planning program yet; _start_program must run first.")
        return self._ctl

    def _covers(self, rings: set[str], pegs: set[str], lower_bound_only: bool = False) -> bool:
        """Whether the current program holds these objects, for plans of any length (or, with
        ``lower_bound_only``, for plans of lower-bound length only)."""
        return (
            self._ctl is not None
            and rings <= set(self._rings)
            and pegs <= set(self._pegs)
            and (lower_bound_only or not self._lower_bound_only)
        )

    @staticmethod
    def _home_pegs_suffice(facts: SensedFacts, mode: str, optimize: bool, lb: int) -> bool:
        """Whether to try a plan of lower-bound length on the smaller program first (free pegs
        left out, shortest.lp's constraints added): a plan it finds is a plan of the domain
        and, being as long as the bound, proven shortest.

        Only when no ring sits on another ring's peg (the bound is then rarely tight: rings
        must be shuffled). In sequential mode every plan of lower-bound length lowers the
        bound by one at every step, so it satisfies shortest.lp (see there) and the best of
        them by the preference is found here too. In parallel mode that argument fails, so
        the smaller program is tried only without ``optimize`` and when the hand-over chain
        sets the bound (where it is tight when a plan avoids needless waits, as in
        ``complete``); otherwise the full program is used at once.
        """
        if not all(peg == ring or peg not in RING_COLOURS for ring, peg in facts.on):
            return False
        return mode == "sequential" or (not optimize and 0 < bounds.handover_bound(facts) == lb)

    def _search(
        self,
        facts: SensedFacts,
        mode: str,
        optimize: bool,
        first: int,
        last: int,
        lb: int,
        deadline: float,
        budget: float,
        header: list[str],
        times: dict[str, float],
        refuted_before: int = 0,
    ) -> PlanResult | None:
        """Solve horizons ``first..last`` in turn on the current program until ``deadline``
        (``time.perf_counter``; ``budget`` is the call's, for the message; ``lb`` the lower
        bound, ``refuted_before`` how many horizons were refuted before ``first``): the first
        plan, a timeout result, or None when every horizon was refuted."""
        parallel = mode == "parallel"
        true = sensed_externals(facts, parallel, optimize)
        # facts about pegs the program leaves out are meant to be ignored (free pegs), but a ring
        # must never sit where the program cannot put it: clingo would ignore that fact silently
        unheld = {sym for sym in true if sym.name == "on"} - self._sensed_set
        if unheld:
            raise RuntimeError(f"The planning program cannot hold {sorted(map(str, unheld))}.")
        for sym in self._sensed:
            self._set(sym, sym in true)
        solve = _section(self._control, "solve")
        solve.opt_mode = "opt" if optimize else "ignore"
        solve.models = 0 if optimize else 1
        # forward, time-ordered decisions (heuristic.lp) suit one action per step, where the
        # remaining-action bound fails a wasted action at once; with two arms per step they do so
        # only when the hand-over chain bounds the horizon tightly, else clasp's default heuristic
        timed = not parallel or bounds.handover_bound(facts) > 0
        _section(self._control, "solver").heuristic = "domain" if timed else self._default_heuristic
        for (name, key), value in PLAIN_SOLVE_OPTIONS.items():
            setattr(_section(self._control, name), key, self._default_options[name, key] if optimize else value)
        # shortest.lp's program keeps extended rules native: clasp's default ("dynamic") rewrites
        # the cardinality constraints (domain.lp's one action per arm and step) into normal rules
        # with auxiliary atoms once a program has more than half as many atoms as rule bodies,
        # which that smaller program crosses (complete: 1,720 auxiliary atoms, more instructions
        # than the 3.3 k rules it saves); the full program stays below and keeps the default
        _section(self._control, "asp").trans_ext = "no" if self._lower_bound_only else self._default_trans_ext
        for refuted, horizon in enumerate(range(first, last + 1), start=refuted_before):
            # each ground call costs a few ms beyond its rules, so after k refuted horizons the
            # next k + 1 are grounded at once
            self._ground_to(horizon, min(last, horizon + refuted), mode, optimize, times)
            self._set_query(horizon)
            outcome, model = self._solve(deadline - time.perf_counter(), times)
            if outcome == "timeout" and model is None:
                explanation = header + [
                    f"timeout: no plan found within {budget:g} s; horizons {lb}..{horizon - 1} were refuted, "
                    f"horizon {horizon} was still being searched."
                ]
                return PlanResult("timeout", horizon, False, explanation=explanation, lower_bound=lb)
            if model is not None:
                symbols, cost = model
                actions = build_actions(symbols, horizon, self._preconditions)
                explanation = header + [self._horizon_sentence(lb, horizon, mode)]
                if optimize:
                    # every model is enumerated until the search ends: an ended search proves the optimum
                    explanation.append(self._preference_sentence(actions, facts, cost, outcome == "sat"))
                explanation += [describe_action(a) for a in actions]
                return PlanResult(
                    "plan",
                    horizon,
                    True,
                    actions,
                    explanation,
                    lower_bound=lb,
                    cost=(cost[0] if cost else 0) if optimize else None,
                )
        return None

    def _set(self, sym: clingo.Symbol, value: bool | None) -> None:
        if self._values.get(sym, "unset") != value:
            self._control.assign_external(sym, value)
            self._values[sym] = value

    def _ground_to(self, horizon: int, ahead: int, mode: str, optimize: bool, times: dict[str, float]) -> None:
        """Make ``horizon`` solvable: when a part it needs is missing (its time steps, their
        preference rules when optimising, the bound's checkpoints of ``mode``, its goal and
        bound checks), ground what the horizons ``horizon..ahead`` (``ahead >= horizon``) need."""
        if not self._missing_parts(horizon, horizon, mode, optimize):
            return
        t0 = time.perf_counter()
        parts = self._missing_parts(horizon, max(horizon, ahead), mode, optimize)
        self._control.ground([(name, [clingo.Number(t)]) for name, t in parts])
        for name, t in parts:
            if name == "state":
                self._values[clingo.Function("query", [clingo.Number(t)])] = False  # new externals start false
        self._parts.update(parts)
        times["ground_s"] += time.perf_counter() - t0

    def _missing_parts(self, first: int, last: int, mode: str, optimize: bool) -> list[tuple[str, int]]:
        """The parts horizons ``first..last`` need that are not grounded yet, in grounding order:
        time steps (and their preference rules), the bound's checkpoints, then the checks."""
        every = PARALLEL_CHECKPOINT_EVERY if mode == "parallel" else SEQUENTIAL_CHECKPOINT_EVERY
        wanted = [(name, t) for t in range(1, last + 1) for name in ("step", "state")]
        wanted += [("optimize_step", t) for t in range(1, last + 1)] if optimize else []
        wanted += [("bound_state", t) for t in range(0, last + 1, every)]
        wanted += [("bound_parallel", t) for t in range(0, last + 1, every)] if mode == "parallel" else []
        wanted += [(name, h) for h in range(first, last + 1) for name in ("check", f"check_{mode}")]
        return [part for part in wanted if part not in self._parts]

    def _set_query(self, horizon: int) -> None:
        if self._query is not None and self._query != horizon:
            self._set(clingo.Function("query", [clingo.Number(self._query)]), False)
        self._set(clingo.Function("query", [clingo.Number(horizon)]), True)
        self._query = horizon

    def _solve(
        self,
        remaining: float,
        times: dict[str, float],
        assumptions: Sequence[tuple[clingo.Symbol, bool] | int] = (),
        on_core: Callable[[Sequence[int]], None] | None = None,
    ) -> tuple[str, _Model | None]:
        """Solve within ``remaining`` seconds: ("sat"|"unsat"|"timeout", last model or None)."""
        best: list[_Model | None] = [None]

        def on_model(m: clingo.Model) -> None:
            best[0] = (m.symbols(shown=True), list(m.cost))

        t0 = time.perf_counter()
        try:
            if remaining <= 0:
                return "timeout", None
            with self._control.solve(
                on_model=on_model, on_core=on_core, assumptions=list(assumptions), async_=True
            ) as handle:
                if not handle.wait(remaining):
                    handle.cancel()
                    return "timeout", best[0]
                res = handle.get()
            if res.satisfiable:
                return "sat", best[0]
            return "unsat", None
        finally:
            times["solve_s"] += time.perf_counter() - t0

    def _horizon_sentence(self, lb: int, horizon: int, mode: str) -> str:
        per = "one action per step" if mode == "sequential" else "one action per arm per step"
        if horizon == 0:
            return "The goal holds already: every ring in the task is on the peg of its colour and released; nothing to do."
        if horizon == lb:
            return f"Horizon {horizon} ({per}) is the shortest: it equals the admissible lower bound from per-ring action counts."
        return (
            f"Horizon {horizon} ({per}) is the shortest: the lower bound is {lb} and the solver refuted "
            f"horizon{'s' if horizon - lb > 1 else ''} {lb}{'..' + str(horizon - 1) if horizon - lb > 1 else ''}."
        )

    def _preference_sentence(self, actions: Sequence[Action], facts: SensedFacts, cost: list[int], proven: bool) -> str:
        order: list[tuple[str, int | None]] = []
        came_to: dict[str, str] = {}
        for a in actions:  # pick-ups as optimize.lp defines them: a grasp right after the move to the ring
            ring = a.args[2] if len(a.args) == 3 else None
            if (
                a.kind == "grasp"
                and ring is not None
                and came_to.get(a.arm) == ring
                and ring not in [c for c, _ in order]
            ):
                order.append((ring, facts.distance(a.arm, ring)))
            came_to[a.arm] = (ring or "") if a.kind == "move_ring" else ""
        listed = ", then ".join(f"{c} ({d} mm)" if d is not None else c for c, d in order)
        inversions = cost[0] if cost else 0
        status = "optimal" if proven else "best found before the time budget ran out"
        return (
            f"Optimisation (closest ring first): rings picked up {listed or 'none'}; {inversions} inversion(s) "
            f"of the closest-first order ({status})."
        )

    def _finish(self, result: PlanResult, times: dict[str, float], start: float) -> PlanResult:
        result.times = {
            "ground_s": times["ground_s"],
            "solve_s": times["solve_s"],
            "total_s": time.perf_counter() - start,
        }
        return result


def _section(ctl: clingo.Control, name: str) -> clingo.Configuration:
    """The configuration section ``name`` (``solve``, ``solver``) of a control."""
    section = getattr(ctl.configuration, name)
    if not isinstance(section, clingo.Configuration):  # a leaf option, not a section: a wrong name
        raise RuntimeError(f"clingo's configuration has no section {name!r}.")
    return section

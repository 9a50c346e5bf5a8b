"""Reference: the unpruned baseline, our domain alone in a plain multi-shot horizon loop.

A fresh ``clingo.Control`` per call; the planner's ``domain.lp`` (actions, preconditions,
effects, the three executability constraints, the physical rules and the goal) without our
pruning rules, remaining-action bound or lower bound; horizons tried from 1 upward, one time
step grounded and solved at a time, the sensed facts assigned as externals. With
``optimize`` the same preference (``optimize.lp``) is added. Its shortest horizons must equal
ours. The ratio against it is what our pruning, bound and lower bound buy on our own
domain. It is not the paper's planner: the paper's encoding is not published, and its Table I
(1.78 s on ``complete``, horizons from 1 as here) is far below this baseline's time on the
same task, which goes almost entirely into proving the horizons just below the shortest one
impossible (see the README's Benchmarks section).
"""

from __future__ import annotations

import time

import clingo

from autosurg.reasoning.planner import encoding_text, objects_program, sensed_externals
from autosurg.world import PEG_NAMES, RING_COLOURS, SensedFacts

BASELINE_ENCODING = ("domain.lp",)
BASELINE_OPTIMIZE_ENCODING = ("domain.lp", "optimize.lp")


def baseline_program(facts: SensedFacts, mode: str, optimize: bool) -> clingo.Control:
    """A fresh Control: the domain (and the preference) with every object of the task, as in
    the paper; ``base`` and time 0 grounded, goals, constraints and sensed facts assigned."""
    ctl = clingo.Control(
        ["--warn=none", "--opt-mode=opt" if optimize else "--opt-mode=ignore", "0" if optimize else "1"]
    )
    ctl.add(
        "base",
        [],
        encoding_text(BASELINE_OPTIMIZE_ENCODING if optimize else BASELINE_ENCODING)
        + "\n#program base.\n"
        + objects_program(RING_COLOURS, PEG_NAMES),
    )
    ctl.ground([("base", []), ("state", [clingo.Number(0)])])
    F = clingo.Function
    for ring in RING_COLOURS:
        ctl.assign_external(F("goal", [F(ring)]), True)
    for name in ("grasp_closed", "move_on_peg", "occupied_peg"):
        ctl.assign_external(F("enforce", [F(name)]), True)
    for sym in sensed_externals(facts, mode == "parallel"):
        ctl.assign_external(sym, True)
    return ctl


def add_horizon(ctl: clingo.Control, t: int, optimize: bool) -> None:
    """Ground time step ``t`` and make ``t`` the horizon solved next (query(t) on, query(t-1) off)."""
    n = clingo.Number(t)
    ctl.ground([("step", [n]), ("state", [n]), ("check", [n])] + ([("optimize_step", [n])] if optimize else []))
    if t > 1:
        ctl.assign_external(clingo.Function("query", [clingo.Number(t - 1)]), False)
    ctl.assign_external(clingo.Function("query", [n]), True)


def baseline_plan(
    facts: SensedFacts, mode: str, optimize: bool, timeout: float, max_horizon: int = 80
) -> tuple[int | None, float]:
    """Shortest horizon (None on timeout or beyond ``max_horizon``) and wall time of the call."""
    start = time.perf_counter()
    ctl = baseline_program(facts, mode, optimize)
    for t in range(1, max_horizon + 1):
        add_horizon(ctl, t, optimize)
        remaining = timeout - (time.perf_counter() - start)
        if remaining <= 0:
            return None, time.perf_counter() - start
        with ctl.solve(async_=True) as handle:
            if not handle.wait(remaining):
                handle.cancel()
                return None, time.perf_counter() - start
            if handle.get().satisfiable:
                return t, time.perf_counter() - start
    return None, time.perf_counter() - start

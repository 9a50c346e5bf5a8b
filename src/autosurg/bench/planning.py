"""``autosurg bench planning``: the paper's Table I, with three references in the same run.

Rows ``<scenario>/<mode>[/optimize]`` time our planner from scratch: ``median_s`` is a fresh
``TaskPlanner`` per run, so construction, all grounding and solving are included (``ground_s``
and ``solve_s`` split the last run; freeing the clingo Control afterwards is timed apart as
``free_s``, as the references' Controls are freed after their time is taken). The references,
each on the same problem, with the same shortest horizon checked:

* ``baseline_*``: :mod:`autosurg.bench.baseline`, our ``domain.lp`` alone (no pruning, no
  remaining-action bound, no lower bound) in a multi-shot loop from horizon 1, a fresh
  Control per call: what our planner's additions to the domain buy. Not the paper's encoding.
* ``incmode_*``: :mod:`autosurg.bench.incmode`, the same domain run by clingo's own
  incremental mode (``#include <incmode>.``), the way an ASP user would run it; its time
  includes reading and parsing the program (``incmode_parse_s`` of it). With ``optimize`` the
  optimum's number of inversions (``incmode_cost``) must equal ours (``cost``).
* ``fast_downward_*``: :mod:`autosurg.bench.fast_downward`, optimal Fast Downward on a PDDL
  model, on sequential rows without optimisation only (the model has neither parallel plans
  nor the preference: other rows carry ``fast_downward_note`` instead). ``fast_downward_total_s``
  is the whole call (writing PDDL, three process start-ups, translation, search),
  ``fast_downward_search_s`` the A* search alone as Fast Downward logs it; our ``median_s``
  includes grounding, clingo's counterpart of translation, so ``speedup_vs_fast_downward_search``
  compares our grounding and solving with their search only.

``paper_s`` is the paper's Table I on its hardware, on the row of the scenario's own mode
(scenario C is the paper's parallel run). Rows ``replan/<scenario>`` time a re-plan on a
live planner after one sensed fact changed. Every call has a time budget; a reference that
runs out of it is reported at the budget (its speedup is then a lower bound, flagged by
``<ref>_timed_out``). A slow reference is repeated fewer times (at least 3, until its runs
took 30 s).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

from rich.console import Console

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.world import SensedFacts, load_scenario

from .baseline import baseline_plan
from .incmode import IncmodeReference

ROWS = [
    ("a", "sequential", False),
    ("a", "sequential", True),
    ("a", "parallel", False),
    ("a", "parallel", True),
    ("b", "sequential", False),
    ("b", "parallel", False),
    ("c", "sequential", False),
    ("c", "parallel", False),
    ("complete", "sequential", False),
    ("complete", "sequential", True),
    ("complete", "parallel", False),
    ("complete", "parallel", True),
]
REFERENCE_BUDGET_S = 60.0
SLOW_REFERENCE_S = 30.0
# the paper's Table I (s, its hardware), by scenario and optimisation; it ran each scenario in
# the mode our scenario files give (C in parallel, the others sequential)
PAPER_S = {
    ("a", False): 0.108,
    ("a", True): 0.424,
    ("b", False): 0.133,
    ("c", False): 0.113,
    ("complete", False): 1.780,
    ("complete", True): 8.636,
}


def changed_fact(facts: SensedFacts) -> SensedFacts:
    """The same facts with one changed: the first ring that lies free on the base is pushed
    across the centre line (now reached by the other arm); otherwise the first ring sitting on a
    peg falls off it onto its arm's side of the base."""
    atoms = facts.to_atoms()
    for arm, ring in sorted(facts.reachable_rings):
        if facts.ring_on(ring) is None:
            other = "psm2" if arm == "psm1" else "psm1"
            return SensedFacts.from_atoms(
                [a for a in atoms if f"ring,{ring}" not in a or a.startswith("distance")]
                + [f"reachable({other},ring,{ring})"]
            )
    ring, _ = sorted(facts.on)[0]
    return SensedFacts.from_atoms([a for a in atoms if not a.startswith(f"on(ring,{ring},")])


def time_fresh_planner(facts: SensedFacts, mode: str, optimize: bool, repeat: int) -> tuple[float, float, Any]:
    """Medians of (planning with a new TaskPlanner, freeing it afterwards) over ``repeat`` runs
    after one untimed run, and the last result."""
    plan_s, free_s, result = [], [], None
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        planner = TaskPlanner()
        result = planner.plan(facts, mode, optimize, timeout=REFERENCE_BUDGET_S)
        t1 = time.perf_counter()
        del planner
        t2 = time.perf_counter()
        if i:
            plan_s.append(t1 - t0)
            free_s.append(t2 - t1)
    return statistics.median(plan_s), statistics.median(free_s), result


def repeat_reference(call: Callable[[], Any], repeat: int, failed: Callable[[Any], bool]) -> list[Any]:
    """Results of up to ``repeat`` calls; fewer once the calls took SLOW_REFERENCE_S (at least
    3 calls), one when the first fails (no plan, out of time)."""
    results, spent = [], 0.0
    for i in range(repeat):
        t0 = time.perf_counter()
        results.append(call())
        spent += time.perf_counter() - t0
        if failed(results[-1]) or (i >= 2 and spent > SLOW_REFERENCE_S):
            break
    return results


def _median(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return statistics.median(known) if known else None


def _baseline_keys(facts: SensedFacts, mode: str, optimize: bool, repeat: int, median: float) -> dict[str, Any]:
    runs = repeat_reference(
        lambda: baseline_plan(facts, mode, optimize, REFERENCE_BUDGET_S), repeat, lambda r: r[0] is None
    )
    out = {
        "baseline_median_s": statistics.median(r[1] for r in runs),
        "baseline_runs": len(runs),
        "baseline_horizon": runs[-1][0],
        "baseline_timed_out": runs[-1][0] is None,
    }
    out["speedup_vs_baseline"] = out["baseline_median_s"] / median
    return out


def _incmode_keys(
    ref: IncmodeReference, facts: SensedFacts, mode: str, optimize: bool, repeat: int, median: float
) -> dict[str, Any]:
    runs = repeat_reference(
        lambda: ref.solve(facts, mode, optimize, REFERENCE_BUDGET_S), repeat, lambda r: r.horizon is None
    )
    out = {
        "incmode_median_s": statistics.median(r.elapsed_s for r in runs),
        "incmode_runs": len(runs),
        "incmode_parse_s": ref.parse_s(facts, mode, optimize),
        "incmode_horizon": runs[-1].horizon,
        "incmode_timed_out": runs[-1].horizon is None,
    }
    if optimize:
        out["incmode_cost"] = runs[-1].cost
    out["speedup_vs_incmode"] = out["incmode_median_s"] / median
    return out


def _fast_downward_keys(fd: Any, facts: SensedFacts, repeat: int, median: float) -> dict[str, Any]:
    problem = fd.problem(facts)
    runs = repeat_reference(lambda: fd.solve(problem, REFERENCE_BUDGET_S), repeat, lambda r: r.plan_length is None)
    out: dict[str, Any] = {
        "fast_downward_total_s": statistics.median(r.total_s for r in runs),
        "fast_downward_planner_s": _median([r.planner_s for r in runs]),
        "fast_downward_translate_s": _median([r.translate_s for r in runs]),
        "fast_downward_search_s": _median([r.search_s for r in runs]),
        "fast_downward_runs": len(runs),
        "fast_downward_plan_length": runs[-1].plan_length,
        "fast_downward_timed_out": runs[-1].plan_length is None,
    }
    search = out["fast_downward_search_s"]
    out["speedup_vs_fast_downward_search"] = None if search is None else search / median
    out["speedup_vs_fast_downward_total"] = out["fast_downward_total_s"] / median
    return out


def _table_row(
    name: str,
    mode: str,
    optimize: bool,
    repeat: int,
    fd: Any,
    incmode: IncmodeReference,
    console: Console,
    ours: tuple[float, float, Any],
) -> dict[str, Any]:
    """One row: ``ours`` = :func:`time_fresh_planner`'s (median, free, result), timed before any
    reference ran, then the references on the same facts."""
    facts = facts_from_scenario(load_scenario(name))
    label = f"{name}/{mode}" + ("/optimize" if optimize else "")
    console.print(f"[dim]{label} ...[/dim]")
    median, free, result = ours
    row: dict[str, Any] = {
        "name": label,
        "horizon": result.horizon,
        "status": result.status,
        "optimal": result.optimal,
        "median_s": median,
        "runs": repeat,
        "free_s": free,
        "ground_s": result.times["ground_s"],
        "solve_s": result.times["solve_s"],
    }
    if optimize:
        row["cost"] = result.cost
    if (name, optimize) in PAPER_S and mode == load_scenario(name).mode:
        row["paper_s"] = PAPER_S[(name, optimize)]
    row.update(_baseline_keys(facts, mode, optimize, repeat, median))
    row.update(_incmode_keys(incmode, facts, mode, optimize, repeat, median))
    if mode != "sequential" or optimize:
        row["fast_downward_note"] = (
            "not compared: the PDDL model has no parallel plans"
            if mode != "sequential"
            else "not compared: the PDDL model has no preference"
        )
    elif fd is not None:
        row.update(_fast_downward_keys(fd, facts, repeat, median))
    for ref in ("baseline", "incmode", "fast_downward"):
        found = row.get(f"{ref}_plan_length" if ref == "fast_downward" else f"{ref}_horizon")
        if found is not None and found != result.horizon:
            console.print(f"[red]{label}: {ref} found horizon {found}, ours {result.horizon}[/red]")
    if optimize and row.get("incmode_cost") is not None and row["incmode_cost"] != result.cost:
        console.print(
            f"[red]{label}: clingo's incremental mode found an optimum of {row['incmode_cost']} "
            f"inversions, ours {result.cost}[/red]"
        )
    return row


def _replan_row(name: str, repeat: int) -> dict[str, Any]:
    scenario = load_scenario(name)
    facts = facts_from_scenario(scenario)
    changed = changed_fact(facts)
    planner = TaskPlanner()
    planner.plan(facts, scenario.mode)

    def replan() -> tuple[float, Any]:
        planner.plan(facts, scenario.mode)  # back to the original, untimed below
        t0 = time.perf_counter()
        res = planner.plan(changed, scenario.mode)
        return time.perf_counter() - t0, res

    samples = [replan() for _ in range(repeat)]
    return {
        "name": f"replan/{name}",
        "median_s": statistics.median(s for s, _ in samples),
        "runs": repeat,
        "horizon": samples[-1][1].horizon,
        "mode": scenario.mode,
        "change": "ring pushed across the centre line" if name != "b" else "ring fell off its peg",
    }


def run(repeat: int | None, console: Console) -> list[dict[str, Any]]:
    repeat = repeat or 10
    try:
        from .fast_downward import FastDownward

        fd = FastDownward()
    except ImportError:
        fd = None
        console.print("Fast Downward reference unavailable: pip install 'autosurg[bench]'")
    # ours first, every row and the re-plans, in a process no reference has run in: after the
    # baseline's clingo runs on `complete` the same plan of ours took 40 ms instead of 31
    # (measured side by side in one process; the allocator keeps what those runs grew)
    ours = {row: time_fresh_planner(facts_from_scenario(load_scenario(row[0])), row[1], row[2], repeat) for row in ROWS}
    replans = [_replan_row(name, repeat) for name in ("a", "b", "c", "complete")]
    incmode = IncmodeReference()
    try:
        rows = [_table_row(*row, repeat, fd, incmode, console, ours[row]) for row in ROWS]
    finally:
        incmode.close()
    return rows + replans


#: keys shown in the printed table (the JSON file has every key)
TABLE_COLUMNS = [
    "name",
    "horizon",
    "median_s",
    "speedup_vs_baseline",
    "incmode_median_s",
    "speedup_vs_incmode",
    "fast_downward_search_s",
    "speedup_vs_fast_downward_search",
    "fast_downward_total_s",
    "paper_s",
]

"""``autosurg bench planning``: the paper's Table I, with two references in the same run.

Rows ``<scenario>/<mode>[/optimize]``: our planner from scratch (``median_s``: a fresh
``TaskPlanner`` each run, so construction, all grounding and solving are included, as for
the references; ``ground_s``/``solve_s`` of the last run; freeing the clingo Control
afterwards is timed apart as ``free_s``, as the baseline's Control is freed after its time is
taken), the paper-faithful baseline (:mod:`autosurg.bench.baseline`) and Fast Downward
(optimal, on the PDDL model; sequential semantics only). Rows ``replan/<scenario>``
time a re-plan on a live planner after one sensed fact changed. Every call has a time budget;
a reference that runs out of it is reported at the budget (its speedup is then a lower bound,
flagged by ``<ref>_timed_out``).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

from rich.console import Console

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.world import SensedFacts, load_scenario

from .baseline import baseline_plan

ROWS = [
    ("a", "sequential", False), ("a", "sequential", True), ("a", "parallel", False), ("a", "parallel", True),
    ("b", "sequential", False), ("b", "parallel", False),
    ("c", "sequential", False), ("c", "parallel", False),
    ("complete", "sequential", False), ("complete", "sequential", True),
    ("complete", "parallel", False), ("complete", "parallel", True),
]
REFERENCE_BUDGET_S = 60.0
PAPER_S = {("a", False): 0.108, ("a", True): 0.424, ("b", False): 0.133, ("c", False): 0.113,
           ("complete", False): 1.780, ("complete", True): 8.636}


def changed_fact(facts: SensedFacts) -> SensedFacts:
    """The same facts with one changed: the first ring that lies free on the base is pushed
    across the centre line (now reached by the other arm); otherwise the first ring sitting on a
    peg falls off it onto its arm's side of the base."""
    atoms = facts.to_atoms()
    for arm, ring in sorted(facts.reachable_rings):
        if facts.ring_on(ring) is None:
            other = "psm2" if arm == "psm1" else "psm1"
            return SensedFacts.from_atoms([a for a in atoms if f"ring,{ring}" not in a or a.startswith("distance")] +
                                          [f"reachable({other},ring,{ring})"])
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


def run(repeat: int | None, console: Console) -> list[dict[str, Any]]:
    repeat = repeat or 10
    rows: list[dict[str, Any]] = []
    try:
        from .fast_downward import FastDownward
        fd = FastDownward()
    except ImportError:
        fd = None
        console.print("Fast Downward reference unavailable: pip install 'autosurg[bench]'")
    fd_cache: dict[str, tuple[int | None, float, bool]] = {}
    for name, mode, optimize in ROWS:
        facts = facts_from_scenario(load_scenario(name))
        label = f"{name}/{mode}" + ("/optimize" if optimize else "")
        console.print(f"[dim]{label} ...[/dim]")
        median, free, result = time_fresh_planner(facts, mode, optimize, repeat)
        row: dict[str, Any] = {"name": label, "horizon": result.horizon, "status": result.status, "optimal": result.optimal,
                               "median_s": median, "runs": repeat, "free_s": free,
                               "ground_s": result.times["ground_s"], "solve_s": result.times["solve_s"]}
        if (name, optimize) in PAPER_S and mode == "sequential":
            row["paper_s"] = PAPER_S[(name, optimize)]
        # the paper-faithful baseline: fewer runs when one run is slow
        samples, horizon = [], None
        for i in range(repeat):
            horizon, elapsed = baseline_plan(facts, mode, optimize, REFERENCE_BUDGET_S)
            samples.append(elapsed)
            if horizon is None or (i >= 2 and sum(samples) > 30):
                break
        row["baseline_median_s"] = statistics.median(samples)
        row["baseline_runs"] = len(samples)
        row["baseline_horizon"] = horizon
        row["baseline_timed_out"] = horizon is None
        row["speedup_vs_baseline"] = row["baseline_median_s"] / row["median_s"]
        if fd is not None:
            if name not in fd_cache:
                problem = fd.problem(facts)
                fd_samples, length = [], None
                for i in range(repeat):
                    length, elapsed = fd.solve(problem, REFERENCE_BUDGET_S)
                    fd_samples.append(elapsed)
                    if length is None or (i >= 2 and sum(fd_samples) > 30):
                        break
                fd_cache[name] = (length, statistics.median(fd_samples), len(fd_samples))
            length, fd_median, fd_runs = fd_cache[name]
            row.update({"fast_downward_median_s": fd_median, "fast_downward_runs": fd_runs,
                        "fast_downward_plan_length": length, "fast_downward_model": "sequential",
                        "speedup_vs_fast_downward": fd_median / row["median_s"]})
            if mode == "sequential" and length is not None and length != result.horizon:
                console.print(f"[red]{label}: Fast Downward plan length {length} != our horizon {result.horizon}[/red]")
        if horizon is not None and horizon != result.horizon:
            console.print(f"[red]{label}: baseline horizon {horizon} != our horizon {result.horizon}[/red]")
        rows.append(row)
    for name in ("a", "b", "c", "complete"):
        facts = facts_from_scenario(load_scenario(name))
        mode = load_scenario(name).mode
        changed = changed_fact(facts)
        planner = TaskPlanner()
        planner.plan(facts, mode)

        def replan() -> Any:
            planner.plan(facts, mode)  # back to the original, untimed below
            t0 = time.perf_counter()
            res = planner.plan(changed, mode)
            return time.perf_counter() - t0, res

        samples = [replan() for _ in range(repeat)]
        rows.append({"name": f"replan/{name}", "median_s": statistics.median(s for s, _ in samples), "runs": repeat,
                     "horizon": samples[-1][1].horizon, "mode": mode,
                     "change": "ring pushed across the centre line" if name != "b" else "ring fell off its peg"})
    return rows


#: keys shown in the printed table (the JSON file has every key)
TABLE_COLUMNS = ["name", "horizon", "median_s", "baseline_median_s", "speedup_vs_baseline",
                 "fast_downward_median_s", "speedup_vs_fast_downward", "paper_s"]

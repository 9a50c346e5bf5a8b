"""Cold-plan wall times of one checkout, to run against another in turn on the same host:

    PYTHONPATH=<checkout>/src python benchmarks/plan_side_by_side.py

A fresh ``TaskPlanner`` per plan (construction, grounding, solving), medians of 11, for the
rows where the reference model's pruning rules moved the time (README, Planning).
"""

from __future__ import annotations

import statistics
import time

from autosurg.awareness import facts_from_scenario
from autosurg.reasoning import TaskPlanner
from autosurg.world import load_scenario

ROWS = (("complete", "sequential"), ("complete", "parallel"), ("b", "sequential"), ("b", "parallel"))

for name, mode in ROWS:
    facts = facts_from_scenario(load_scenario(name))
    wall = []
    for _ in range(11):
        t0 = time.perf_counter()
        planner = TaskPlanner()
        result = planner.plan(facts, mode, False)
        wall.append(time.perf_counter() - t0)
        del planner
    print(f"{name}/{mode}: horizon {result.horizon}, median {1000 * statistics.median(wall):.1f} ms")

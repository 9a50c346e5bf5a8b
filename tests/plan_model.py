"""The reference model of the domain for the tests: the plan checker and breadth-first search
(both live in the package, :mod:`autosurg.reasoning.model` and :mod:`autosurg.reasoning.search`,
so that ``autosurg check planner`` ships with it)."""

from __future__ import annotations

from autosurg.reasoning.model import Problem
from autosurg.reasoning.search import check_plan, shortest_horizon
from autosurg.world import SensedFacts

__all__ = ["bfs_horizon", "check_plan"]


def bfs_horizon(facts: SensedFacts, parallel: bool) -> int | None:
    """Shortest horizon by breadth-first search over the reference model, None when no plan exists."""
    return shortest_horizon(Problem.from_facts(facts), parallel)

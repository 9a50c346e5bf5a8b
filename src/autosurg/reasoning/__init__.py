"""Task reasoning: the paper's ASP encoding solved with clingo (multi-shot).

``TaskPlanner`` turns :class:`autosurg.world.SensedFacts` into a proven-shortest,
explained :class:`PlanResult`. The encoding lives in ``encoding/*.lp`` (package data):
``domain.lp`` (the paper's actions, externals, constraints and goal), ``pruning.lp``
(canonical-form rules that keep the shortest horizon) and ``optimize.lp`` (closest ring
first).
"""

from .bounds import lower_bound
from .plan import Action, PlanResult
from .planner import PlannerError, TaskPlanner, encoding_text

__all__ = ["Action", "PlanResult", "PlannerError", "TaskPlanner", "encoding_text", "lower_bound"]

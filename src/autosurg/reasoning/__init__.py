"""Task reasoning: the paper's ASP encoding solved with clingo (multi-shot).

``TaskPlanner`` turns :class:`autosurg.world.SensedFacts` into a proven-shortest, explained
:class:`PlanResult`. The encoding lives in ``encoding/*.lp`` (package data): ``domain.lp`` (the
paper's actions, externals, constraints and goal) and, beside it, ``pruning.lp`` (canonical-form
rules that keep the shortest horizon), ``heuristic.lp``, ``bound.lp`` (admissible bounds inside
the search), ``optimize.lp`` (closest ring first) and ``shortest.lp`` (plans of lower-bound
length). The domain's rules are written once in Python in :mod:`~autosurg.reasoning.model`, the
reference everything else is generated from or checked against: the per-ring costs the bounds
use (:mod:`~autosurg.reasoning.costs`), the search and plan checker
(:mod:`~autosurg.reasoning.search`) behind ``autosurg check planner``
(:mod:`~autosurg.reasoning.differential`, :mod:`~autosurg.reasoning.generate`), and the proof
that no plan exists (:mod:`~autosurg.reasoning.feasibility`).
"""

from .bounds import lower_bound
from .plan import Action, PlanResult
from .planner import PlannerError, TaskPlanner, encoding_text

__all__ = ["Action", "PlanResult", "PlannerError", "TaskPlanner", "encoding_text", "lower_bound"]

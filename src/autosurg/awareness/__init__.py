"""Situation awareness: symbolic facts, targets and failure checks from what is sensed.

This first part turns a scenario's geometry into the planner's sensed facts; the
supervisor issue extends it to camera observations and arm kinematics.
"""

from .scenario_facts import arms_reaching, facts_from_scenario

__all__ = ["arms_reaching", "facts_from_scenario"]

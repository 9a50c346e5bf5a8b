"""Campaigns: many randomised episodes and their statistics.

:mod:`.generator` draws valid random scenario files from a seed (the realism benchmark and
campaign specs use it).
"""

from .generator import GeneratorSpec, random_scenario, random_scenario_data, random_scenario_yaml, ring_patterns

__all__ = ["GeneratorSpec", "random_scenario", "random_scenario_data", "random_scenario_yaml", "ring_patterns"]

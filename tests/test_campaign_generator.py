"""The random scenario generator: valid, realisable, plannable, reproducible, every pattern."""

from __future__ import annotations

import pytest
import yaml

from autosurg.awareness import facts_from_scenario
from autosurg.campaign import GeneratorSpec, random_scenario, random_scenario_yaml, ring_patterns
from autosurg.campaign.generator import PATTERNS
from autosurg.reasoning import TaskPlanner
from autosurg.sim.layout import realisability_problems
from autosurg.world import InputError, parse_scenario

SEEDS = range(12)


@pytest.fixture(scope="module")
def drawn():
    return {s: random_scenario(s) for s in SEEDS}


def test_every_drawn_scenario_loads_is_realisable_and_plannable(drawn):
    planner = TaskPlanner(timeout=20)
    for seed, sc in drawn.items():
        # the file itself, read back as a user would
        again = parse_scenario(random_scenario_yaml(seed), source=f"seed {seed}")
        assert again.rings == sc.rings and again.pegs == sc.pegs
        assert realisability_problems(sc) == [], seed
        patterns = ring_patterns(sc)
        assert any(p not in ("hidden", "own_peg") for p in patterns.values()), seed
        result = planner.plan(facts_from_scenario(sc), sc.mode)
        assert result.status == "plan" and result.actions, (seed, result.explanation)


def test_the_generator_is_reproducible_and_seeds_differ():
    assert random_scenario_yaml(5) == random_scenario_yaml(5)
    assert len({random_scenario_yaml(s) for s in range(6)}) == 6
    assert "seed 5" in yaml.safe_load(random_scenario_yaml(5))["description"]


def test_every_pattern_side_and_count_is_drawn(drawn):
    # cheap to draw without the realisability check: the pattern mix is decided before it
    seen = {p for sc in drawn.values() for p in ring_patterns(sc).values()}
    counts = {len(sc.rings) for sc in drawn.values()}
    sides = {sc.ring_position(c)[0] < 0 for sc in drawn.values() for c in sc.rings if sc.ring_position(c) is not None}
    more = (
        {p for s in range(40, 70) for p in ring_patterns(random_scenario(s)).values()}
        if seen != set(PATTERNS)
        else set()
    )
    assert seen | more == set(PATTERNS)
    assert counts >= {1, 2, 3} and sides == {True, False}


def test_a_spec_that_allows_no_scenario_is_refused_in_one_sentence():
    with pytest.raises(InputError, match="No valid scenario"):
        random_scenario(0, GeneratorSpec(min_rings=3, max_rings=3, weights=(("hand", 1.0),)))
    with pytest.raises(InputError, match="pattern"):
        GeneratorSpec(weights=(("floating", 1.0),))

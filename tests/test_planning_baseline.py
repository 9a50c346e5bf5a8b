"""The paper-faithful baseline of ``autosurg bench planning`` plans the same problems as ours."""

from __future__ import annotations

import clingo
import pytest

from autosurg.awareness import facts_from_scenario
from autosurg.bench.baseline import BASELINE_OPTIMIZE_ENCODING, baseline_plan
from autosurg.reasoning import TaskPlanner
from autosurg.reasoning.planner import encoding_text, objects_program, sensed_externals
from autosurg.world import PEG_NAMES, RING_COLOURS, load_scenario


@pytest.mark.parametrize(
    "name,mode,optimize", [("a", "sequential", False), ("a", "sequential", True), ("c", "parallel", False)]
)
def test_baseline_finds_our_shortest_horizon(name: str, mode: str, optimize: bool) -> None:
    facts = facts_from_scenario(load_scenario(name))
    horizon, elapsed = baseline_plan(facts, mode, optimize, timeout=60)
    assert horizon == TaskPlanner().plan(facts, mode, optimize).horizon and elapsed > 0


def test_baseline_preference_is_grounded() -> None:
    # The baseline's optimisation must rank plans by the same inversions as ours, not a vacuous
    # objective: its program without our pruning rules still grounds the inversion atoms, and
    # the distance externals they read.
    facts = facts_from_scenario(load_scenario("complete"))
    ctl = clingo.Control(["--warn=none"])
    ctl.add(
        "base",
        [],
        encoding_text(BASELINE_OPTIMIZE_ENCODING) + "\n#program base.\n" + objects_program(RING_COLOURS, PEG_NAMES),
    )
    parts = [("base", []), ("state", [clingo.Number(0)])]
    for t in (1, 2, 3):
        parts += [("step", [clingo.Number(t)]), ("state", [clingo.Number(t)]), ("optimize_step", [clingo.Number(t)])]
    ctl.ground(parts)
    inversions = {str(a.symbol) for a in ctl.symbolic_atoms.by_signature("inversion", 3)}
    assert "inversion(yellow,green,3)" in inversions
    assert all(sym in {a.symbol for a in ctl.symbolic_atoms} for sym in sensed_externals(facts, False, True))
